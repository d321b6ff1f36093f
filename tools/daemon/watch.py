"""What watches a run from the control loop's sink: where control ended (for the run's
metrics) and the session's own end condition, and where each message goes (the log, the
simulated world's samples, the steering commands taken)."""

from __future__ import annotations

import bisect
import threading

from ..logs.run_log import McapLog
from ..logs.world_feed import WORLD_RATE, world_message
from .commands import CommandServer
from .progress import Ticker


class Ending:
    """Watches the run from the loop's sink: where control ended (the last control cycle
    before the ramp-out, for the run's metrics), and the session's own end condition."""

    def __init__(self, backend, until, stop: threading.Event):
        self.backend, self.until, self.stop = backend, until, stop
        self.reason: str | None = None
        self.time = 0.0  # s on the run's clock at the end of the last control cycle
        self._world_time = 0.0  # the world's clock then
        self.still = 0.0  # s of the world's clock the still phase took, before the run's t = 0

    @property
    def path_len(self) -> int:
        """The centre-of-mass samples at the end of the last control cycle: those the world
        had taken by its clock then (a backend samples at every step; reading its clock does
        not wait for a step under way, sim.bus.overlap, as reading its path would)."""
        if self.backend is None:
            return 1
        return bisect.bisect_right(self.backend.times, self._world_time)

    def control_cycle(self, t: float, cycle: int, every: int) -> None:
        self.time = t
        if self.backend is not None:
            self._world_time = self.backend.time
            if self.until is not None and self.reason is None and cycle % every == 0:
                self.reason = self.until(self.backend)
                if self.reason:
                    self.stop.set()


def sink(log: McapLog | None, backend, rate: float, end: Ending, ticker: Ticker,
         commands: CommandServer | None = None):
    """Where the loop's messages go: the log, plus the simulated world's pose at 10 Hz (control
    and ramp-out: its "phase" says which); and the run's end watch."""
    every = max(1, int(round(rate / WORLD_RATE)))

    def sink(topic: str, t: float, message: dict) -> None:
        run = topic == "/loop" and message["phase"] == "run"
        if topic == "/loop":
            ticker.record(message)
        if run:  # t is the cycle's start: control has lasted to its end
            end.control_cycle(t + 1.0 / rate, message["cycle"], every)
            if commands is not None:  # steering taken between this cycle and the next
                for record in commands.take(t + 1.0 / rate):
                    if log is not None:
                        log.write("/command", t + 1.0 / rate, record)
        if log is None:
            return
        log.write(topic, t, message)
        if (backend is not None and topic == "/loop" and message["cycle"] % every == 0
                and message["phase"] != "start"):
            log.write("/world", t, world_message(backend, message["phase"]))
    return sink
