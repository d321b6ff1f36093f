"""Peg arrays (the paper's Fig. 3): lattices and seeded random boards, and the rules both
engines share about them: where the straight snake starts, which pegs are cleared from its
lane, how a board spec is written and when the front half has left the pegs. The planar world
(pymunk) and the 3-D one (MuJoCo) build the same board from the same spec and seed.

All arrays fill a rectangle [0, length] x [-width/2, width/2] (metres); the snake starts inside
its left edge, pointing in (+x). Defaults suit the 18-module snake (1.15 m long, 5.08 cm wide,
lateral excursion of the eta = 1.5, A0 = 1 serpenoid about 0.1 m): pegs of 3 cm radius, 0.25 m
apart on a lattice, and for random boards the same density with at least 0.17 m between peg
centres (rejection sampling). These figures are our choice; the paper gives none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

PEG_RADIUS = 0.03  # m
SPACING = 0.25  # m, lattice pitch and mean spacing of random boards
LENGTH, WIDTH = 2.5, 1.5  # m
ENTRY_X = 0.0  # the boards' entry edge: the snake starts just inside it, pointing in (+x)
TAIL_X = 0.05  # m: where the straight snake's tail lies at the start
LANE_CLEARANCE = 0.01  # m: pegs closer than this to the straight body's surface are left out
PEG_FRICTION = 0.1  # sleeve-to-peg Coulomb coefficient (docs/simulator.md)

BOARD_HELP = ("free | pegs:SEED[:SPACING[:RADIUS]] (random board) | lattice:SPACING[:JITTER] "
              "(square) | hex:SPACING[:JITTER]")
TWIN = "3d"  # a board's 3-D twin is its kind with this suffix: pegs:1100 -> pegs3d:1100


def twin(spec: str) -> str:
    """The 3-D twin's spec of a board spec (or of a help text's entry)."""
    kind, sep, rest = spec.partition(":")
    return f"{kind}{TWIN}{sep}{rest}"


def planar(spec: str) -> str | None:
    """The board spec a 3-D twin's spec is the twin of; None if `spec` is no twin's."""
    kind, sep, rest = spec.partition(":")
    board = kind.removesuffix(TWIN)
    return f"{board}{sep}{rest}" if board != kind and board in BOARD_KINDS else None


@dataclass(frozen=True)
class PegArray:
    centres: np.ndarray  # (P, 2) m
    radius: float
    kind: str  # "free", "square", "hex", "random"
    seed: int | None = None

    def __len__(self) -> int:
        return len(self.centres)

    def clear_of(self, a: np.ndarray, b: np.ndarray, clearance: float) -> "PegArray":
        """The array without pegs whose surface comes within `clearance` of the segment a-b
        (the snake's straight body at the start)."""
        if not len(self.centres):
            return self
        a, b = np.asarray(a, float), np.asarray(b, float)
        ab = b - a
        t = np.clip(((self.centres - a) @ ab) / (ab @ ab), 0.0, 1.0)
        d = np.linalg.norm(self.centres - (a + t[:, None] * ab), axis=1)
        keep = d > self.radius + clearance
        return PegArray(self.centres[keep], self.radius, self.kind, self.seed)

    def hull(self) -> np.ndarray:
        """Convex hull of the peg centres, counter-clockwise (Andrew's monotone chain)."""
        return self._hull

    @cached_property
    def _hull(self) -> np.ndarray:  # the board never changes: worked out once
        return convex_hull(self.centres)

    def inside_hull(self, points: np.ndarray) -> np.ndarray:
        """Which points lie inside (or on) the convex hull of the pegs."""
        return inside_convex(self.hull(), np.atleast_2d(points))


def head_x(n_modules: int, module_length: float, tail_x: float = TAIL_X) -> float:
    """The straight snake's head (its front face) along x at the start, the tail at `tail_x`."""
    return tail_x + n_modules * module_length


def for_snake(pegs: PegArray, n_modules: int, module_length: float, module_radius: float, *,
              tail_x: float = TAIL_X, clearance: float = LANE_CLEARANCE) -> PegArray:
    """The board the straight snake starts on: `pegs` without those within `clearance` of its
    body's surface, the body lying along +x from `tail_x` to its head."""
    return pegs.clear_of((tail_x, 0.0), (head_x(n_modules, module_length, tail_x), 0.0),
                         module_radius + clearance)


def front_half_outside(pegs: PegArray, modules: np.ndarray) -> bool:
    """True once every module of the front half (`modules`, head first, x and y in the first
    two columns) has left the convex hull of the pegs: the paper's end of a trial. A board
    with fewer than three pegs has no hull, so never."""
    if len(pegs.hull()) < 3:
        return False
    front = np.asarray(modules, dtype=float)[: len(modules) // 2, :2]
    return not pegs.inside_hull(front).any()


BOARD_KINDS = ("free", "pegs", "lattice", "hex")
BOARD_HELP_3D = " | ".join(twin(entry) for entry in BOARD_HELP.split(" | "))


def parse_board(spec: str) -> PegArray:
    """A board spec (BOARD_HELP) as its peg array; ValueError says what a spec looks like."""
    kind, _, rest = spec.partition(":")
    args = rest.split(":") if rest else []

    def number(i: int, name: str, kind_of=float):
        try:
            return kind_of(args[i])
        except ValueError:
            what = "an integer" if kind_of is int else "a number (metres or a fraction)"
            raise ValueError(f"world {spec!r}: {name} must be {what}, not {args[i]!r} "
                             f"(expected {BOARD_HELP})") from None
    try:
        if kind == "free" and not args:
            return free()
        if kind == "pegs" and 1 <= len(args) <= 3:
            seed = number(0, "SEED", int)
            spacing = number(1, "SPACING") if len(args) >= 2 else SPACING
            radius = number(2, "RADIUS") if len(args) == 3 else PEG_RADIUS
            return random_board(seed, spacing, radius=radius)
        if kind in ("lattice", "hex") and 1 <= len(args) <= 2:
            spacing = number(0, "SPACING")
            jitter = number(1, "JITTER") if len(args) == 2 else 0.0
            return lattice(spacing, "square" if kind == "lattice" else "hex", jitter=jitter)
    except ValueError as exc:
        if str(exc).startswith(f"world {spec!r}"):
            raise
        raise ValueError(f"world {spec!r}: {exc}") from None
    raise ValueError(f"world {spec!r}: expected {BOARD_HELP}")


def free() -> PegArray:
    return PegArray(np.zeros((0, 2)), PEG_RADIUS, "free")


def lattice(spacing: float = SPACING, kind: str = "square", *, radius: float = PEG_RADIUS,
            jitter: float = 0.0, seed: int = 0, length: float = LENGTH,
            width: float = WIDTH) -> PegArray:
    """A square or hexagonal lattice of pitch `spacing`; each peg moved by up to
    jitter * spacing in x and y (uniform, from `seed`)."""
    _check(spacing, radius, length, width)
    if kind not in ("square", "hex"):
        raise ValueError(f"lattice kind must be 'square' or 'hex', not {kind!r}")
    if not 0 <= jitter < 0.5:
        raise ValueError(f"jitter is a fraction of the spacing in [0, 0.5), not {jitter}")
    row = spacing * (math.sqrt(3) / 2 if kind == "hex" else 1.0)
    ys = np.arange(-width / 2, width / 2 + 1e-9, row)
    pts = []
    for r, y in enumerate(ys):
        shift = spacing / 2 if kind == "hex" and r % 2 else 0.0
        xs = np.arange(shift, length + 1e-9, spacing)
        pts.extend((x, y) for x in xs)
    centres = np.array(pts, dtype=float)
    if jitter:
        centres += np.random.default_rng(seed).uniform(-jitter, jitter, centres.shape) * spacing
    return PegArray(centres, radius, kind, seed if jitter else None)


def random_board(seed: int, spacing: float = SPACING, *, radius: float = PEG_RADIUS,
                 min_gap: float | None = None, length: float = LENGTH,
                 width: float = WIDTH, max_tries: int = 200000) -> PegArray:
    """A seeded random board: length * width / spacing^2 pegs placed uniformly at random,
    each at least `min_gap` (default 0.68 * spacing) from the others, centre to centre."""
    _check(spacing, radius, length, width)
    gap = 0.68 * spacing if min_gap is None else float(min_gap)
    if gap < 2 * radius:
        raise ValueError(f"min_gap {gap} m lets pegs of radius {radius} m overlap")
    rng = np.random.default_rng(seed)
    target = int(round(length * width / spacing ** 2))
    placed = np.empty((target, 2))
    count = 0
    for _ in range(max_tries):
        p = rng.uniform((0.0, -width / 2), (length, width / 2))
        if count == 0 or np.min(np.sum((placed[:count] - p) ** 2, axis=1)) >= gap * gap:
            placed[count] = p
            count += 1
            if count == target:
                break
    else:
        raise ValueError(f"could place only {count} of {target} pegs {gap} m apart: "
                         f"lower min_gap or raise spacing")
    return PegArray(placed, radius, "random", seed)


def _check(spacing: float, radius: float, length: float, width: float) -> None:
    if not spacing > 2 * radius:
        raise ValueError(f"spacing {spacing} m must exceed the peg diameter {2 * radius} m")
    if not radius > 0 or not length > 0 or not width > 0:
        raise ValueError("peg radius and board size must be positive")


def convex_hull(points: np.ndarray) -> np.ndarray:
    pts = sorted(map(tuple, np.asarray(points, dtype=float)))
    if len(pts) < 3:
        return np.array(pts).reshape(-1, 2)

    def half(seq):
        out: list[tuple[float, float]] = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(reversed(pts)))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def inside_convex(hull: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points inside a counter-clockwise convex polygon (an empty or degenerate hull has no
    inside)."""
    if len(hull) < 3:
        return np.zeros(len(points), dtype=bool)
    a, b = hull, np.roll(hull, -1, axis=0)
    edge = b - a
    rel = points[:, None, :] - a[None, :, :]
    cross = edge[None, :, 0] * rel[:, :, 1] - edge[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= -1e-12, axis=1)
