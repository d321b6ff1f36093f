"""Progress bars on a terminal (tqdm, on standard error): a daemon run's simulated time, real-time
factor, cycles and missing feedback. Quiet when standard error is not a terminal, with
`--quiet`, and for runs that end within 2 s."""

from __future__ import annotations

import math
import sys
import time
from contextlib import contextmanager

from tqdm import tqdm

from ..daemon import progress

DELAY = 2.0  # s of wall time before a bar appears: short runs stay quiet


def wanted(quiet: bool = False) -> bool:
    """A bar, unless asked for quiet or standard error is not a terminal (a pipe, a file)."""
    return not quiet and sys.stderr.isatty()


@contextmanager
def run_bar(total_s: float, enabled: bool, what: str = "run"):
    """A bar over `total_s` seconds of the run's clock (inf: a counter) while the block runs."""
    if not enabled:
        yield
        return
    bar = tqdm(total=total_s if math.isfinite(total_s) else None, unit="s", desc=what,
               delay=DELAY, file=sys.stderr, dynamic_ncols=True, leave=False,
               bar_format="{desc}: {n:.1f}/{total:.1f} s |{bar}|{postfix}"
               if math.isfinite(total_s) else "{desc}: {n:.1f} s{postfix}")
    started = time.perf_counter()

    def on_tick(tick: progress.Tick) -> None:
        wall = time.perf_counter() - started
        bar.set_postfix_str(f"x{tick.t / wall:.1f} real time, {tick.cycles} cycles, "
                            f"{tick.missing} missing feedback", refresh=False)
        bar.update(tick.seconds)

    stop = progress.listen(on_tick)
    try:
        yield
    finally:
        stop()
        bar.close()


@contextmanager
def frame_bar(total: int, enabled: bool):
    """A bar over `total` frames being drawn; yields the callback `advance(done, total)`."""
    bar = tqdm(total=total, unit="frame", desc="drawing", file=sys.stderr, dynamic_ncols=True,
               leave=False, disable=not enabled)
    try:
        yield lambda done, _total: bar.update(done - bar.n)
    finally:
        bar.close()
