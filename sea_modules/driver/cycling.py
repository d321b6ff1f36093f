"""One control cycle for every module at once (part of `ModuleGroup`): GROUP_POS frames, then
SYNC, then the frames that answer it (FEEDBACK from every module, the IMU frames from those
scheduled for them at this cycle), decoded for the whole group by reading name
(sea_modules.driver.readings)."""

from __future__ import annotations

import time
from typing import Sequence

import numpy as np

from ..protocol import GROUP_POS, SYNC
from ..records import Feedback
from .readings import OPTIONAL, decode_feedback

__all__ = ["Cycling", "decode_feedback"]

_GP_FIELD = GROUP_POS.fields[0]
_KEEP = _GP_FIELD.keep
IMU_LOST_AFTER = 5  # cycles: a module whose due IMU frames stay away this long is not waited for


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

    def _due(self, wire_cycle: int) -> np.ndarray | None:
        """The optional frames due at this cycle (slots x modules), or None for none: a module's
        IMU frames at every cycle that is a multiple of its imu_divider, unless it has not sent
        them for IMU_LOST_AFTER cycles (then it is not waited for; what it sends is kept)."""
        div = self._imu_divider
        if not np.count_nonzero(div):  # no module asked for IMU frames (a quarter of .any())
            return None
        due = (div > 0) & (wire_cycle % np.maximum(div, 1) == 0) & ~self._imu_lost
        return np.where(OPTIONAL[:, None], due[None, :], False) if due.any() else None

    def cycle(self, setpoints: Sequence[float] | np.ndarray | None = None, *,
              timeout: float | None = None) -> Feedback:
        """Send setpoints (rad, NaN = keep) and SYNC; collect this cycle's readings.

        Setpoints travel in GROUP_POS frames (1e-4 rad), four modules a frame. `setpoints=None`
        sends SYNC only. Waits at most `timeout` (default `feedback_timeout`) after SYNC for
        every module's FEEDBACK and the IMU frames due.
        """
        self._check_alive()
        frames: list[tuple[int, bytes]] = []
        if setpoints is not None:
            frames = self._setpoint_frames(self._column(setpoints, "setpoints"))
        wait = self.feedback_timeout if timeout is None else timeout
        rx = self._rx
        with self._cycle_lock:
            with self._lock:
                self._cycle += 1
                self._wire_cycle = self._cycle & 0xFF
                rx.begin(self._due(self._wire_cycle))
                self._collecting = True
            self._send_frames(frames, strict=False)
            t_sync = time.perf_counter()
            self._send(SYNC.frame_id(), bytes([self._wire_cycle]), strict=False)
            deadline = t_sync + wait
            with self._cond:
                if self._synchronous:
                    self._settle_at = self.bus.frames_answered - self._read_before
                while not rx.complete and self._rx_error is None:
                    if self._settle_at is not None and self._reads >= self._settle_at:
                        break  # every answer is in: what is missing will not come
                    remaining = deadline - time.perf_counter()
                    if remaining <= 0:
                        break
                    self._cond.wait(remaining)
                self._collecting = False
                self._settle_at = None
                last = self._rx_last_time if rx.complete else time.perf_counter()
                return self._finish_cycle(t_sync, last)

    def _finish_cycle(self, t_sync: float, t_last: float) -> Feedback:
        """Decode the cycle's frames (one numpy pass a frame kind), update the counters (under
        _lock). The arrays handed out are never written again: each cycle makes new ones."""
        rx, c = self._rx, self._counters
        values, received, invalid = rx.decode()
        fresh = received["position"]
        c.cycles += 1
        c.invalid_frames += invalid
        if np.count_nonzero(fresh) != self.n:  # (a quarter of .all()'s cost)
            c.missing_feedback += ~fresh
        c.consecutive_missing = np.where(fresh, 0, c.consecutive_missing + 1)
        if rx.wanted > self.n or np.count_nonzero(self._imu_divider):
            self._imu_missing(rx)
        return Feedback(cycle=self._cycle, timestamp=t_sync, latency=t_last - t_sync,
                        values=values, received=received, expected=rx.due())

    def _imu_missing(self, rx) -> None:
        """Count the IMU frames due and not in; a module whose due frames stay away for
        IMU_LOST_AFTER cycles is not waited for, and one whose frames come again is."""
        due = rx.expect[1:].any(axis=0)
        got = rx.got[1:].all(axis=0)
        missing = due & ~got
        self._counters.missing_imu += missing
        self._imu_run = np.where(missing, self._imu_run + 1, np.where(got, 0, self._imu_run))
        self._imu_lost = (self._imu_lost | (self._imu_run >= IMU_LOST_AFTER)) & ~got
