"""The realtime loop's wait for its next period."""

from __future__ import annotations

import time


def sleep_until(deadline: float) -> None:
    """Sleep to 200 us before `deadline`, then spin: about 1 us late on this machine, against
    about 100 us for a plain sleep (BENCHMARKS.md, the loop)."""
    while True:
        left = deadline - time.perf_counter()
        if left <= 0:
            return
        if left > 0.0002:
            time.sleep(left - 0.0002)
