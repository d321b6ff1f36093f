"""One control cycle for every module at once (part of `ModuleGroup`): GROUP_POS frames, then
SYNC, then the FEEDBACK of that cycle, decoded for the whole group in one numpy pass."""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np

from ..protocol import FEEDBACK, GROUP_POS, SYNC
from ..records import Feedback


_FB_VALUES = ("position", "deflection", "torque")
_GP_FIELD = GROUP_POS.fields[0]
_KEEP = _GP_FIELD.keep


def decode_feedback(raw: bytes, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decode n FEEDBACK payloads laid end to end in one pass: returns (values (n, 3) of
    position, deflection, torque in SI units; status bytes (n,); valid mask (n,))."""
    rec = FEEDBACK.unpack_batch(raw, n)
    return FEEDBACK.physical_batch(rec, _FB_VALUES), rec["status"], FEEDBACK.valid_batch(rec)


class Cycling:
    """Mixed into ModuleGroup (sea_modules.driver.group), whose state it shares."""

    def _setpoint_frames(self, setpoints: np.ndarray) -> list[tuple[int, bytes]]:
        raw = np.full((len(self._groups), 4), _KEEP, dtype="<i2")
        raw[self._group_row, self._group_slot] = _GP_FIELD.to_raw_array(setpoints)
        return [(fid, row.tobytes()) for fid, row in zip(self._group_ids, raw)]

    def _column(self, values, name: str) -> np.ndarray:
        a = np.asarray(values, dtype=float)
        if a.shape != (self.n,):
            raise ValueError(f"{name}: expected shape ({self.n},), got {a.shape}")
        return a

    def cycle(self, setpoints: Sequence[float] | np.ndarray | None = None, *,
              timeout: float | None = None) -> Feedback:
        """Send setpoints (rad, NaN = keep) and SYNC; collect this cycle's FEEDBACK.

        Setpoints travel in GROUP_POS frames (1e-4 rad), four modules a frame. `setpoints=None`
        sends SYNC only. Waits at most `timeout` (default `feedback_timeout`) after SYNC.
        """
        self._check_alive()
        frames: list[tuple[int, bytes]] = []
        if setpoints is not None:
            frames = self._setpoint_frames(self._column(setpoints, "setpoints"))
        wait = self.feedback_timeout if timeout is None else timeout
        with self._cycle_lock:
            with self._lock:
                self._cycle += 1
                self._wire_cycle = self._cycle & 0xFF
                self._fb_got[:] = False
                self._fb_count = 0
                self._collecting = True
            self._send_frames(frames, strict=False)
            t_sync = time.perf_counter()
            self._send(SYNC.frame_id(), bytes([self._wire_cycle]), strict=False)
            deadline = t_sync + wait
            with self._cond:
                if self._synchronous:
                    self._settle_at = self.bus.frames_answered - self._read_before
                while self._fb_count < self.n and self._rx_error is None:
                    if self._settle_at is not None and self._reads >= self._settle_at:
                        break  # every answer is in: what is missing will not come
                    remaining = deadline - time.perf_counter()
                    if remaining <= 0:
                        break
                    self._cond.wait(remaining)
                self._collecting = False
                self._settle_at = None
                got = self._fb_got.copy()
                raw = bytes(self._fb_raw)
                last = self._fb_last_time if self._fb_count == self.n else time.perf_counter()
                return self._finish_cycle(got, raw, t_sync, last)

    def _finish_cycle(self, got: np.ndarray, raw: bytes, t_sync: float, t_last: float) -> Feedback:
        """Decode the batch (one numpy pass), validate, update counters (under _lock).
        The arrays handed out are never written again: each cycle merges into new ones."""
        values, status, valid = decode_feedback(raw, self.n)
        fresh = got & valid
        c = self._counters
        c.cycles += 1
        if np.count_nonzero(fresh) != self.n:  # (a quarter of .all()'s cost)
            c.invalid_frames += int((got & ~valid).sum())
            c.missing_feedback += ~fresh
            values = np.where(fresh[:, None], values, self._last_values)
            status = np.where(fresh, status, self._last_status)
        c.consecutive_missing = np.where(fresh, 0, c.consecutive_missing + 1)
        self._last_values, self._last_status = values, status
        pos, defl, torque = values.T
        return Feedback(
            cycle=self._cycle, timestamp=t_sync, latency=t_last - t_sync, position=pos,
            deflection=defl, motor_position=pos + defl, torque=torque, status=status.copy(),
            fresh=fresh,
        )
