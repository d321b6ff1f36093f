"""How far the runs of this process have got, for whoever watches: `sea control`'s bar on a
terminal (tools/cli/bar.py), and an experiment's bar over its trials (tools.experiments.runner),
which counts simulated seconds rather than whole trials.

The session reports each second of its run's clock (the control and the ramp-out) as a `Tick`
to every listener registered here; nothing listens unless someone asks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Tick:
    seconds: float  # of the run's clock since the last tick
    t: float  # the run's clock now, s
    cycles: int  # control cycles so far
    missing: int  # module-cycles without usable feedback so far


Listener = Callable[[Tick], None]
_listeners: list[Listener] = []


def listen(listener: Listener) -> Callable[[], None]:
    """Call `listener` with every tick from now on; returns the function that stops it."""
    _listeners.append(listener)
    return lambda: _listeners.remove(listener) if listener in _listeners else None


def tick(event: Tick) -> None:
    for listener in list(_listeners):
        listener(event)


class Ticker:
    """The session side: fed every /loop record, ticks once a second of the run's clock and
    once more at the end for the remainder."""

    def __init__(self, rate: float):
        self.every = max(1, int(round(rate)))
        self.dt = 1.0 / rate
        self.records = self.cycles = self.missing = 0
        self.reported = 0.0

    def record(self, message: dict) -> None:
        self.records += 1
        self.cycles += message.get("phase", "run") == "run"
        self.missing += message["missing"]
        if self.records % self.every == 0 and _listeners:
            self._tick()

    def finish(self) -> None:
        if _listeners and self.records * self.dt > self.reported:
            self._tick()

    def _tick(self) -> None:
        t = self.records * self.dt
        tick(Tick(t - self.reported, t, self.cycles, self.missing))
        self.reported = t
