"""What passes between the firmware model and a physics backend: the servo modes a module
commands, and what its electronics measure. All arrays are (N,) in module order, SI units."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

LIMP, POSITION = 0, 1  # servo modes: no torque (the output back-drives the motor), or track


@dataclass(frozen=True)
class Sensors:
    """What a module's electronics can measure."""

    output_angle: np.ndarray  # output-side encoder
    motor_angle: np.ndarray  # motor-side encoder (after the gearbox)
    output_velocity: np.ndarray
    motor_velocity: np.ndarray
    torque_saturated: np.ndarray  # bool: the motor is at its torque limit
    motor_temperature: np.ndarray  # degC
    board_temperature: np.ndarray  # degC
    current: np.ndarray  # A
    voltage: np.ndarray  # V


class Physics(Protocol):
    """What the firmware model drives: N series-elastic joints in some world (the backends of
    sim.physics implement it: `sim.physics.backend.PhysicsBackend`)."""

    n: int
    time: float

    def command(self, mode: np.ndarray, target: np.ndarray, velocity_ff: np.ndarray,
                speed_limit: np.ndarray, torque_limit: np.ndarray) -> None: ...

    def sense(self) -> Sensors: ...
