"""Which modules' IMUs the estimate may trust this cycle: a module whose IMU frames stopped
coming (a dead part, a lost frame) or whose readings stopped changing (a stuck part: a live
MEMS sensor's noise never repeats all six values to the bit) is left out, and said once."""

from __future__ import annotations

import numpy as np

DEAD_AFTER = 10  # cycles without an IMU sample that make a module's IMU dead
STUCK_AFTER = 10  # samples in a row, every value the same to the bit, that make it stuck


class ImuHealth:
    """The state of n modules' IMUs. `update` takes a cycle's readings and says which modules
    to use; `news` then holds what changed ("dead", "stuck" or "back", by module column)."""

    def __init__(self, n: int, present: np.ndarray | None = None) -> None:
        self.n = n
        self.present = np.ones(n, dtype=bool) if present is None else np.asarray(present, bool)
        self.silent = np.zeros(n, dtype=np.int64)  # cycles since the last sample
        self.repeats = np.zeros(n, dtype=np.int64)  # samples equal to the one before
        self.dead = np.zeros(n, dtype=bool)
        self.stuck = np.zeros(n, dtype=bool)
        self._gyro = np.full((n, 3), np.nan)
        self._accel = np.full((n, 3), np.nan)
        self.news: list[tuple[str, int]] = []

    @property
    def usable(self) -> np.ndarray:
        return self.present & ~self.dead & ~self.stuck

    def update(self, gyro: np.ndarray, accel: np.ndarray, fresh: np.ndarray,
               due: bool = True) -> np.ndarray:
        """The modules whose IMU sample of this cycle may be used. `due`: whether samples
        were due this cycle at all (a divider above 1 leaves cycles without)."""
        self.news = []
        fresh = np.asarray(fresh, dtype=bool) & self.present
        same = fresh & (gyro == self._gyro).all(axis=1) & (accel == self._accel).all(axis=1)
        self.repeats = np.where(fresh, np.where(same, self.repeats + 1, 0), self.repeats)
        self._gyro = np.where(fresh[:, None], gyro, self._gyro)
        self._accel = np.where(fresh[:, None], accel, self._accel)
        if due:
            self.silent = np.where(fresh, 0, self.silent + 1)
        if self.silent.max() >= DEAD_AFTER:
            self._mark(self.present & (self.silent >= DEAD_AFTER), self.dead, "dead")
        if self.repeats.max() >= STUCK_AFTER:
            self._mark(self.repeats >= STUCK_AFTER, self.stuck, "stuck")
        if self.dead.any() or self.stuck.any():
            back = (self.dead & (self.silent == 0)) | (self.stuck & fresh & ~same)
            for i in np.flatnonzero(back):
                self.news.append(("back", int(i)))
            self.dead &= ~(self.silent == 0)
            self.stuck &= ~(fresh & ~same)
        return fresh & self.usable

    def _mark(self, now: np.ndarray, state: np.ndarray, what: str) -> None:
        for i in np.flatnonzero(now & ~state):
            self.news.append((what, int(i)))
        state |= now
