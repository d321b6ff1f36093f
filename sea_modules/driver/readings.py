"""A cycle's readings (part of `ModuleGroup`): the frames that answer a SYNC, collected for every
module into one buffer per frame kind, and decoded into the per-cycle readings by name, in one
numpy pass per frame kind. Both the buffers and the columns come from the frame table's
declarations (`sea_modules.protocol.READINGS`, `CYCLE_FRAMES`): a new reading is a new line
there, not a new buffer here (docs/observation.md)."""

from __future__ import annotations

import numpy as np

from ..protocol import CYCLE_FRAMES, FEEDBACK, READINGS

FEEDBACK_VALUES = ("position", "deflection", "torque")  # FEEDBACK's consecutive int16 fields

# each cycle frame's readings: (name, fields, raw: a bit field kept as its integers)
_BY_FRAME = [[(r.name, r.fields, r.axes == "bits") for r in READINGS if r.frame is spec]
             for spec in CYCLE_FRAMES]
OPTIONAL = np.array([any(r.optional for r in READINGS if r.frame is spec) for spec in CYCLE_FRAMES])
_SLOT = [(r, next(k for k, spec in enumerate(CYCLE_FRAMES) if spec is r.frame)) for r in READINGS]


def decode_feedback(raw: bytes, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decode n FEEDBACK payloads laid end to end in one pass: returns (values (n, 3) of
    position, deflection, torque in SI units; status bytes (n,); valid mask (n,))."""
    rec = FEEDBACK.unpack_batch(raw, n)
    return FEEDBACK.physical_batch(rec, FEEDBACK_VALUES), rec["status"], FEEDBACK.valid_batch(rec)


class CycleFrames:
    """What n modules answer to one SYNC. Slot k holds frames of kind CYCLE_FRAMES[k] (FEEDBACK
    first), column i the module in the group's column i. `expect` says which frames this cycle
    should bring: every FEEDBACK, and the optional frames of the modules scheduled for them."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.raw = [bytearray(spec.length * n) for spec in CYCLE_FRAMES]
        self.got = np.zeros((len(CYCLE_FRAMES), n), dtype=bool)
        self.expect = np.zeros_like(self.got)
        self.expect[0] = True
        self.count = 0  # expected frames in
        self.wanted = n  # expected frames in all
        self.cycle_at = [spec.offset("cycle") for spec in CYCLE_FRAMES]
        self.lengths = [spec.length for spec in CYCLE_FRAMES]
        # last good values, handed out for modules with nothing fresh (zeros before the first)
        self.last = {r.name: (np.zeros(n, dtype=np.uint8) if r.axes == "bits" else
                              np.zeros((n, r.width)) if r.width > 1 else np.zeros(n))
                     for r in READINGS}
        self._received = {r.name: np.zeros(n, dtype=bool) for r in READINGS}

    def begin(self, optional: np.ndarray | None) -> None:
        """A new cycle: nothing in; `optional` (slots x n, or None for none) the optional frames
        expected."""
        self.got[:] = False
        self.count = 0
        if optional is None:
            self.expect[1:] = False
            self.wanted = self.n
        else:
            self.expect[1:] = optional[1:]
            self.wanted = self.n + int(np.count_nonzero(optional[1:]))

    def put(self, slot: int, i: int, data: bytes) -> bool:
        """Keep a frame of this cycle (its length and cycle echo checked by the caller); False
        for a second one of the same kind from the same module."""
        if self.got[slot, i]:
            return False
        length = self.lengths[slot]
        self.raw[slot][length * i:length * (i + 1)] = data
        self.got[slot, i] = True
        if self.expect[slot, i]:
            self.count += 1
        return True

    @property
    def complete(self) -> bool:
        return self.count >= self.wanted

    def due(self) -> dict[str, np.ndarray]:
        """Each reading's mask of the modules whose frame for it was due this cycle."""
        expect = self.expect.copy()  # the buffer's own is the next cycle's
        return {r.name: expect[slot] for r, slot in _SLOT}

    def decode(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], int]:
        """(each reading's values, each reading's fresh mask, frames in but invalid). Values of
        a module whose frame did not come (or came invalid) are its last good ones. A frame kind
        that no module sent this cycle costs nothing."""
        values, received, invalid = {}, {}, 0
        for slot, (spec, readings) in enumerate(zip(CYCLE_FRAMES, _BY_FRAME)):
            got = self.got[slot]
            if slot and not np.count_nonzero(got):  # an optional kind, none in: the last ones
                for name, _, _ in readings:
                    values[name] = self.last[name]
                    received[name] = self._received[name]
                continue
            rec = spec.unpack_batch(bytes(self.raw[slot]), self.n)
            valid = spec.valid_batch(rec)
            fresh = got & valid
            invalid += int(np.count_nonzero(got & ~valid))
            whole = np.count_nonzero(fresh) == self.n  # (a quarter of .all()'s cost)
            for name, fields, bits in readings:
                if bits:
                    v = rec[fields[0]].copy()
                else:
                    v = spec.physical_batch(rec, fields)
                    if v.shape[1] == 1:
                        v = v[:, 0]
                if not whole:
                    v = np.where(fresh if v.ndim == 1 else fresh[:, None], v, self.last[name])
                values[name] = self.last[name] = v
                received[name] = fresh
        return values, received, invalid
