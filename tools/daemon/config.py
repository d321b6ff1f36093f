"""What a run of the control loop is given and gives back (tools.daemon.loop): the host's
limits, read from the modules, the loop's configuration, and its result."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .stats import LoopStats


@dataclass(frozen=True)
class Limits:
    """Per-module limits the host applies to its setpoints and to the feedback it trusts: the
    modules' own position_min, position_max, speed_limit and torque_limit registers."""

    position_min: np.ndarray
    position_max: np.ndarray
    speed_limit: np.ndarray  # rad/s
    torque_limit: np.ndarray  # N m

    @classmethod
    def read(cls, group) -> "Limits":
        """Read them from the modules of `group` (a ModuleGroup)."""
        def column(name: str) -> np.ndarray:
            values = group.read_all(name)
            return np.array([values[n] for n in group.nodes])
        return cls(*(column(name) for name in
                     ("position_min", "position_max", "speed_limit", "torque_limit")))


def default_lost_after(rate: float, watchdog_ms: float) -> int:
    """Cycles of missing feedback after which a module is lost: as long as the modules' own
    watchdog (the patience they give the host), and never fewer than 3."""
    return max(3, math.ceil(watchdog_ms * rate / 1000.0 - 1e-9))


@dataclass
class LoopConfig:
    rate: float = 100.0
    mode: str = "lockstep"  # or "realtime"
    duration: float = 10.0  # s of control, ramps excluded; inf: until stopped
    ramp: float = 2.0  # s, in and out
    lost_after: int = 5  # consecutive cycles without usable feedback that make a module lost
    feedback_fraction: float = 0.8  # realtime: feedback deadline as a fraction of the period
    lockstep_timeout: float = 2.0  # s, lockstep: how long a feedback may take at all
    limits: Limits | None = None  # host-side setpoint and torque limits (None: none)
    implausible: float = 1.5  # torque beyond this x torque_limit is not believed
    # a run that skipped more than this fraction of its periods, or lacked usable feedback for
    # more than this fraction of its module-cycles, failed: it did not run the controller at
    # its rate (`sea control --max-overrun-fraction`)
    max_overrun_fraction: float = 0.05
    still: float = 1.0  # s the robot lies still, disabled, before enabling, for the estimator
    #   to calibrate the gyros (only with an estimator: tools.daemon.sensing)

    def check(self) -> None:
        if self.mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be lockstep or realtime, not {self.mode!r}")
        if not self.rate > 0:
            raise ValueError(f"rate must be positive, not {self.rate}")
        if not self.duration > 0 or not self.ramp >= 0:
            raise ValueError("duration must be positive and ramp non-negative")
        if self.lost_after < 1:
            raise ValueError(f"lost_after must be at least 1, not {self.lost_after}")
        if not 0 <= self.max_overrun_fraction <= 1:
            raise ValueError("max_overrun_fraction must be in 0..1, not "
                             f"{self.max_overrun_fraction}")


@dataclass
class LoopResult:
    ok: bool
    reason: str  # "finished", "stopped", "lost module ..."
    stats: LoopStats
    sim_time: float
