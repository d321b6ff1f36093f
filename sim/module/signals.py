"""What passes between the firmware model and a physics backend: the servo modes a module
commands, what its electronics measure, and the motion its IMU feels. Arrays are (N,) in module
order, or (N, 3) for a vector in each module's own frame, SI units."""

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


GRAVITY = 9.81  # m/s^2, the worlds' (sim.physics)


@dataclass(frozen=True)
class Inertial:
    """The motion of each module's IMU now, exactly (sim.module.imu adds the sensor's errors),
    in the module's own frame (x towards the head, z up when the robot lies straight and flat):
    the angular velocity, and the specific force, the acceleration less gravity, so
    (0, 0, +g) at rest on level ground."""

    gyro: np.ndarray  # (N, 3) rad/s
    specific_force: np.ndarray  # (N, 3) m/s^2

    @classmethod
    def at_rest(cls, n: int) -> "Inertial":
        """N modules lying still on level ground."""
        force = np.zeros((n, 3))
        force[:, 2] = GRAVITY
        return cls(np.zeros((n, 3)), force)


class Physics(Protocol):
    """What the firmware model drives: N series-elastic joints in some world (the backends of
    sim.physics implement it: `sim.physics.backend.PhysicsBackend`)."""

    n: int
    time: float

    def command(self, mode: np.ndarray, target: np.ndarray, velocity_ff: np.ndarray,
                speed_limit: np.ndarray, torque_limit: np.ndarray) -> None: ...

    def sense(self) -> Sensors: ...

    def inertial(self) -> Inertial: ...
