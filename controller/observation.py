"""What a controller is handed every cycle: one observation of the robot (docs/controller.md,
"The observation"). The control loop builds it from the modules' readings (the frame table's
per-cycle readings, by name) and, where the modules carry an IMU, the host's estimate of where
the body points (controller.estimation)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

# What a controller reads of an observation (`Controller.senses`). The paper's controllers
# read the joint torques alone: torque-only.
TORQUE = "torque"
TORQUE_ONLY = frozenset({TORQUE})
CHASSIS = "chassis"  # the host's estimate of where the body points (Observation.chassis)


@dataclass(frozen=True)
class Observation:
    """One cycle's observation, one row per module in node order.

    - `tau_ext`: the external joint torques, N m: the negated spring torques the modules report
      (docs/controller.md), a missing module's last;
    - `readings`: every per-cycle reading the modules sent, by the frame table's names
      (`position` rad, `torque` N m, `gyro` (n, 3) rad/s and `accel` (n, 3) m/s^2 in each
      module's own frame where they carry an IMU, ...), with `received[name]` saying which
      modules' values are this cycle's;
    - `chassis`: the estimated body frame (roll, pitch, yaw and their rates), or None where
      there is no IMU to estimate it from.
    """

    tau_ext: np.ndarray
    readings: Mapping[str, np.ndarray] = field(default_factory=dict)
    received: Mapping[str, np.ndarray] = field(default_factory=dict)
    chassis: object | None = None  # controller.estimation.Chassis

    @classmethod
    def of_torque(cls, tau_ext) -> "Observation":
        """An observation of the joint torques alone (what a torque-only controller reads)."""
        return cls(np.asarray(tau_ext, dtype=float))

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.readings[name]
        except KeyError:
            raise KeyError(f"this observation has no reading {name!r}; it has "
                           f"{', '.join(self.readings) or 'the torques alone'}") from None

    def has(self, name: str) -> bool:
        """Whether some module sent `name` this cycle."""
        got = self.received.get(name)
        return got is not None and bool(np.count_nonzero(got))
