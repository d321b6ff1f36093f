"""What a module does with the setpoints it hears (part of `sim.module.firmware.ModuleFirmware`):
GROUP_POS, four modules' positions a frame, and POS_CMD, one module's position, velocity and
torque feed-forward. A setpoint counts only while the module is ENABLED, and feeds its
watchdog."""

from __future__ import annotations

import struct

import numpy as np

from sea_modules.protocol import GROUP_POS, POS_CMD, InvalidFrame, State

_GP_FIELD = GROUP_POS.fields[0]  # the four slots are alike: little-endian int16 each
_GP_STRUCT = struct.Struct("<4h")
assert [f.type for f in GROUP_POS.fields] == ["i16"] * 4 and GROUP_POS.length == 8
assert len({(f.keep, f.lo, f.hi, f.choices, f.scale) for f in GROUP_POS.fields}) == 1
assert _GP_FIELD.choices is None
_GP_KEEP, _GP_LO, _GP_HI = _GP_FIELD.keep, _GP_FIELD.lo, _GP_FIELD.hi


def _group_raw(data: bytes) -> tuple[int, ...] | None:
    """GROUP_POS's four raw setpoints, or None where GROUP_POS.decode_raw refuses the frame
    (its length, or a value outside its field's range that is not the keep value)."""
    if len(data) != GROUP_POS.length:
        return None
    raws = _GP_STRUCT.unpack(data)
    for r in raws:  # Field.valid, for the slots' common field
        if not (r == _GP_KEEP or _GP_LO <= r <= _GP_HI):
            return None
    return raws


class Setpoints:
    """Mixed into ModuleFirmware: uses its state arrays, `col` and `_groups` (`_index_nodes`)."""

    def _group_slots(self, group: int) -> list[tuple[int, int]]:
        """(slot 0..3, column) of each of our modules that GROUP_POS `group` addresses."""
        cached = self._groups.get(group)
        if cached is None:
            cached = [(k, self.col[4 * group + k + 1]) for k in range(4)
                      if 4 * group + k + 1 in self.col]
            self._groups[group] = cached
        return cached

    def _on_group(self, group: int, data: bytes, now: float, heard: np.ndarray) -> None:
        """Latch the setpoints of the modules in the group that heard it. At most four modules
        a frame: scalar Python is quicker here than numpy's calls."""
        pairs = self._group_slots(group)
        if heard is not self._everyone:  # a fault keeps some modules from hearing it
            pairs = [(k, i) for k, i in pairs if heard[i]]
        if not pairs:
            return
        raws = _group_raw(data)
        if raws is None:
            for _, i in pairs:
                self.frames_invalid[i] += 1
            return
        keep, scale, enabled = _GP_FIELD.keep, _GP_FIELD.scale, int(State.ENABLED)
        state, received = self.state, self.frames_received
        for k, i in pairs:
            received[i] += 1
            r = raws[k]
            # keep = the previous setpoint, not a new one for the watchdog; setpoints only
            # count while ENABLED, and never wake a module up
            if r != keep and state[i] == enabled:
                self.setpoint[i] = r * scale
                self.velocity_ff[i] = self.torque_ff[i] = 0.0
                self.fresh_setpoint[i] = True
                self.last_setpoint[i] = now

    def _on_pos_cmd(self, i: int, data: bytes, now: float) -> None:
        try:
            v = POS_CMD.decode(data)
        except InvalidFrame:
            self.frames_invalid[i] += 1
            return
        self.frames_received[i] += 1
        self._latch(i, v["position"], v["velocity_ff"], v["torque_ff"], now)

    def _latch(self, i: int, position: float, vff: float, tff: float, now: float) -> None:
        if self.state[i] != int(State.ENABLED):
            return  # setpoints only count while ENABLED; they never wake a module up
        self.setpoint[i], self.velocity_ff[i], self.torque_ff[i] = position, vff, tff
        self.fresh_setpoint[i] = True
        self.last_setpoint[i] = now
