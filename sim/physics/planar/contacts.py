"""The pegs' impulses on each link of the planar snake, summed over the substeps of a control
period from Chipmunk's arbiters (read in one batch call a substep, added up in numpy)."""

from __future__ import annotations

import numpy as np
from pymunk import batch as pb

FIELDS = (pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID
          | pb.ArbiterFields.TOTAL_IMPULSE | pb.ArbiterFields.CONTACT_COUNT
          | pb.ArbiterFields.POINT_A_1 | pb.ArbiterFields.POINT_B_1)


class PegContacts:
    """`collect()` after every substep; `take()` at the end of a period: (n_links, 3) impulses
    (x, y, moment about the origin) and the number of link-peg contacts, then starts afresh."""

    def __init__(self, space, link_of: dict[int, int], n_links: int):
        self.space, self._link_of, self.n_links = space, link_of, n_links
        self._buf = pb.Buffer()
        self._reset()

    def _reset(self) -> None:
        self._acc = np.zeros((self.n_links, 3))
        self._raw: list[tuple[bytes, bytes]] = []
        self._count = 0

    def collect(self) -> None:
        """Keep this substep's arbiters (one batch read)."""
        buf = self._buf
        buf.clear()
        pb.get_space_arbiters(self.space, FIELDS, buf)
        ints = bytes(buf.int_buf())
        if ints:
            self._raw.append((ints, bytes(buf.float_buf())))

    def take(self) -> tuple[np.ndarray, int]:
        self._sum()
        out = self._acc, self._count
        self._reset()
        return out

    def _sum(self) -> None:
        """The peg impulses on each link over the kept substeps. An arbiter's total impulse is
        the one on its body A; the snake may be either body."""
        if not self._raw:
            return
        ints = np.frombuffer(b"".join(r[0] for r in self._raw), dtype=np.uint64).reshape(-1, 3)
        f = np.frombuffer(b"".join(r[1] for r in self._raw), dtype=np.float64).reshape(-1, 6)
        self._raw = []
        keep = ints[:, 2] > 0  # arbiters with contact points
        ints, f = ints[keep], f[keep]
        if not len(ints):
            return
        link_of = self._link_of
        on_a = np.array([int(a) in link_of for a in ints[:, 0]])
        link = np.array([link_of[int(a if s else b)] for a, b, s in zip(ints[:, 0], ints[:, 1], on_a)])
        sign = np.where(on_a, 1.0, -1.0)
        jx, jy = sign * f[:, 0], sign * f[:, 1]
        px = np.where(on_a, f[:, 2], f[:, 4])
        py = np.where(on_a, f[:, 3], f[:, 5])
        np.add.at(self._acc, (link, 0), jx)
        np.add.at(self._acc, (link, 1), jy)
        np.add.at(self._acc, (link, 2), px * jy - py * jx)
        self._count += int(len(ints))
