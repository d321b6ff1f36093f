"""The physics-backend interface behind the simulated modules, and the ideal backend.

A backend simulates N series-elastic joints: a motor (position servo under speed and torque
limits), a spring of stiffness k from motor to output, and whatever the output link is attached
to. The firmware model (`firmware.py`) only ever calls `command`, `step` and `sense`, so the
ideal backend here and the pymunk and MuJoCo backends of later issues are interchangeable.

All arrays are (N,) in module order, SI units.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller.linalg import expm_batch

LIMP, POSITION = 0, 1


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


class PhysicsBackend(ABC):
    """N series-elastic joints in some world."""

    n: int
    time: float

    @abstractmethod
    def command(self, mode: np.ndarray, target: np.ndarray, velocity_ff: np.ndarray,
                speed_limit: np.ndarray, torque_limit: np.ndarray) -> None:
        """Set each motor's servo: mode LIMP (no torque) or POSITION (motor angle -> target,
        with velocity feed-forward, under the speed limit and the torque limit)."""

    @abstractmethod
    def step(self, dt: float) -> None:
        """Advance the world by dt seconds (the backend may substep)."""

    @abstractmethod
    def sense(self) -> Sensors:
        """Sample the sensors now."""


class IdealBackend(PhysicsBackend):
    """Independent joints: motor -> spring k -> output link of inertia I with viscous damping b.

    The motor side is `motor.SeaMotors` (servo, speed and torque limits, back-drive, limp,
    thermal model), shared with the other backends. Over each substep the output obeys
    I w' = k (theta_m - theta_o) - b w + tau_ext, integrated exactly (zero-order hold on
    theta_m), so it stays stable for any stiffness; a limp output coasts, I w' = -b w + tau_ext.
    `external_torque` is a load on each output (tests, perturbations).
    """

    def __init__(self, n: int, *, spring_k: float | np.ndarray = 20.0,
                 inertia: float | np.ndarray = 2.8e-4, damping: float | np.ndarray = 0.05,
                 servo_rate: float = 200.0, physics_dt: float = 0.001,
                 initial_angle: float | np.ndarray = 0.0, **motor) -> None:
        from .motor import SeaMotors  # motor.py imports Sensors and LIMP from here

        self.n = n
        self.time = 0.0
        self.physics_dt = physics_dt
        self.motors = SeaMotors(n, spring_k=spring_k, servo_rate=servo_rate,
                                initial_angle=initial_angle, **motor)
        self.k = self.motors.k
        self.inertia = np.broadcast_to(np.asarray(inertia, float), (n,)).copy()
        self.damping = np.broadcast_to(np.asarray(damping, float), (n,)).copy()
        self.theta_o = np.broadcast_to(np.asarray(initial_angle, float), (n,)).copy()
        self.omega_o = np.zeros(n)
        self.external_torque = np.zeros(n)
        self._discretised_for: tuple | None = None

    @property
    def theta_m(self) -> np.ndarray:
        return self.motors.theta_m

    @property
    def omega_m(self) -> np.ndarray:
        return self.motors.omega_m

    # -- PhysicsBackend ------------------------------------------------------------------------
    def command(self, mode, target, velocity_ff, speed_limit, torque_limit) -> None:
        self.motors.command(mode, target, velocity_ff, speed_limit, torque_limit)

    def step(self, dt: float) -> None:
        steps = max(1, int(round(dt / self.physics_dt)))
        h = dt / steps
        phi, gamma = self._discretisation(h)
        p00, p01, p10, p11 = phi[:, 0, 0], phi[:, 0, 1], phi[:, 1, 0], phi[:, 1, 1]
        g0, g1 = gamma[:, 0], gamma[:, 1]
        motors = self.motors
        limp = motors.limp
        any_limp = bool(limp.any())
        load = self.external_torque / self.k
        theta_o, omega_o = self.theta_o, self.omega_o
        motors.begin()
        for _ in range(steps):
            u = motors.drive(theta_o, h) + load
            x0, x1 = theta_o, omega_o
            theta_o, omega_o = p00 * x0 + p01 * x1 + g0 * u, p10 * x0 + p11 * x1 + g1 * u
            if any_limp:
                theta_o, omega_o = self._limp(limp, h, x0, x1, theta_o, omega_o)
            motors.backdrive(theta_o)
        self.theta_o, self.omega_o = theta_o, omega_o
        motors.end(theta_o, dt)
        self.time += dt

    def _limp(self, limp, h, x0, x1, theta_o, omega_o):
        """Redo one substep for limp joints: no spring torque, I w' = -b w + tau_ext, solved
        exactly from (x0, x1)."""
        tau, b, i = self.external_torque, self.damping, self.inertia
        decay = np.exp(-b * h / i)
        w_inf = tau / b
        free_w = w_inf + (x1 - w_inf) * decay
        free_theta = x0 + w_inf * h + (x1 - w_inf) * (i / b) * (1 - decay)
        return np.where(limp, free_theta, theta_o), np.where(limp, free_w, omega_o)

    def sense(self) -> Sensors:
        return self.motors.sensors(self.theta_o, self.omega_o)

    # -- internals -----------------------------------------------------------------------------
    def _discretisation(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        key = (h, self.k.tobytes(), self.inertia.tobytes(), self.damping.tobytes())
        if self._discretised_for != key:
            a = np.zeros((self.n, 3, 3))
            a[:, 0, 1] = 1.0
            a[:, 1, 0] = -self.k / self.inertia
            a[:, 1, 1] = -self.damping / self.inertia
            a[:, 1, 2] = self.k / self.inertia  # input: theta_m + tau_ext / k
            e = expm_batch(a * h)
            self._phi, self._gamma = e[:, :2, :2].copy(), e[:, :2, 2].copy()
            self._discretised_for = key
        return self._phi, self._gamma
