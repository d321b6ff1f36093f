"""A backend whose physics runs while its host goes on: the in-process simulator's answer to
a SYNC, overlapped as on a real robot, where the modules move while the host computes.

A module answers a SYNC with its feedback, then applies its latched setpoint, and the period
that follows is physics alone. `Overlapped(backend).begin_step(dt)` starts that period (the
compiled substeps in their own thread, `sim/physics/worker.h`) and returns, so the control loop
decodes the feedback, runs its controller and logs while the engine steps: the two cores of a
machine do the work of one period at once. Every other use of the backend waits for the
period to end first (`settle()`): `command` and `sense`, which the firmware calls, and any
attribute, which the host's ground truth reads. `time` alone is read without waiting: it is
the period's end from the start, as a module's clock is. So a run gives the same numbers,
bit for bit, as with the step taken in one piece (tests/test_overlap.py).
"""

from __future__ import annotations

import threading

from ..physics.backend import PhysicsBackend
from ..module.signals import Sensors


class Overlapped:
    """`backend` with `begin_step` overlapping its caller; see the module's docstring."""

    def __init__(self, backend: PhysicsBackend):
        self.inner = backend
        self._lock = threading.Lock()  # the host's thread and the bus's receiver may both settle
        self._pending = False

    @property
    def time(self) -> float:
        return self.inner.time

    def settle(self) -> None:
        """Wait for the period `begin_step` started, and finish it."""
        if self._pending:
            with self._lock:
                if self._pending:
                    self.inner.finish_step()
                    self._pending = False

    def begin_step(self, dt: float) -> None:
        self.settle()
        with self._lock:
            self.inner.begin_step(dt)
            self._pending = True

    def step(self, dt: float) -> None:
        self.settle()
        self.inner.step(dt)

    def command(self, mode, target, velocity_ff, speed_limit, torque_limit) -> None:
        self.settle()
        self.inner.command(mode, target, velocity_ff, speed_limit, torque_limit)

    def sense(self) -> Sensors:
        self.settle()
        return self.inner.sense()

    def __getattr__(self, name: str):
        if name == "inner":  # not set yet (copying, unpickling): no recursion
            raise AttributeError(name)
        self.settle()
        return getattr(self.inner, name)
