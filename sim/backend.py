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

    The motor is a first-order position servo (bandwidth `servo_rate`, 1/s) whose speed is
    limited, and whose angle is held within torque_limit / k of the output so the spring never
    carries more than the motor can (a torque-limited motor stalls or is back-driven). Over each
    substep the output obeys I w' = k (theta_m - theta_o) - b w + tau_ext, integrated exactly
    (zero-order hold on theta_m), so it stays stable for any stiffness. A limp motor follows the
    output (no spring torque). `external_torque` is a load on each output (tests, perturbations).

    A first-order thermal model heats the motor with winding loss (torque / kt)^2 R and trips
    nothing itself: the firmware reads the temperature.
    """

    def __init__(self, n: int, *, spring_k: float | np.ndarray = 20.0,
                 inertia: float | np.ndarray = 2.8e-4, damping: float | np.ndarray = 0.05,
                 servo_rate: float = 200.0, physics_dt: float = 0.001,
                 initial_angle: float | np.ndarray = 0.0, torque_constant: float = 2.3,
                 winding_resistance: float = 5.0, thermal_resistance: float = 3.0,
                 thermal_time_constant: float = 300.0, ambient: float = 25.0,
                 supply_voltage: float = 24.0) -> None:
        self.n = n
        self.time = 0.0
        self.physics_dt = physics_dt
        self.servo_rate = servo_rate
        self.k = np.broadcast_to(np.asarray(spring_k, float), (n,)).copy()
        self.inertia = np.broadcast_to(np.asarray(inertia, float), (n,)).copy()
        self.damping = np.broadcast_to(np.asarray(damping, float), (n,)).copy()
        self.theta_o = np.broadcast_to(np.asarray(initial_angle, float), (n,)).copy()
        self.omega_o = np.zeros(n)
        self.theta_m = self.theta_o.copy()
        self.omega_m = np.zeros(n)
        self.external_torque = np.zeros(n)
        self.saturated = np.zeros(n, dtype=bool)
        self.mode = np.full(n, LIMP)
        self.target = self.theta_m.copy()
        self.velocity_ff = np.zeros(n)
        self.speed_limit = np.full(n, 6.0)
        self.torque_limit = np.full(n, 7.0)
        self.kt, self.r_winding = torque_constant, winding_resistance
        self.r_thermal, self.tau_thermal = thermal_resistance, thermal_time_constant
        self.ambient, self.supply = ambient, supply_voltage
        self.motor_temperature = np.full(n, ambient)
        self._discretised_for: tuple | None = None

    # -- PhysicsBackend ------------------------------------------------------------------------
    def command(self, mode, target, velocity_ff, speed_limit, torque_limit) -> None:
        self.mode = np.asarray(mode).copy()
        self.target = np.asarray(target, float).copy()
        self.velocity_ff = np.asarray(velocity_ff, float).copy()
        self.speed_limit = np.asarray(speed_limit, float).copy()
        self.torque_limit = np.asarray(torque_limit, float).copy()

    def step(self, dt: float) -> None:
        steps = max(1, int(round(dt / self.physics_dt)))
        h = dt / steps
        phi, gamma = self._discretisation(h)
        p00, p01, p10, p11 = phi[:, 0, 0], phi[:, 0, 1], phi[:, 1, 0], phi[:, 1, 1]
        g0, g1 = gamma[:, 0], gamma[:, 1]
        limp = self.mode == LIMP
        any_limp = bool(limp.any())
        reach = self.torque_limit / self.k
        vmax, kp, target, vff = self.speed_limit, self.servo_rate, self.target, self.velocity_ff
        load = self.external_torque / self.k
        theta_m, theta_o, omega_o = self.theta_m, self.theta_o, self.omega_o
        saturated = np.zeros(self.n, dtype=bool)
        for _ in range(steps):
            rate = np.clip(vff + kp * (target - theta_m), -vmax, vmax)
            free = theta_m + rate * h
            # the spring cannot carry more than the motor's torque limit
            theta_m = np.clip(free, theta_o - reach, theta_o + reach)
            saturated |= theta_m != free
            u = theta_m + load
            x0, x1 = theta_o, omega_o
            theta_o, omega_o = p00 * x0 + p01 * x1 + g0 * u, p10 * x0 + p11 * x1 + g1 * u
            # an output that outran the limit back-drives the motor (spring torque <= limit)
            held = np.clip(theta_m, theta_o - reach, theta_o + reach)
            saturated |= held != theta_m
            theta_m = held
            if any_limp:
                theta_o, omega_o, theta_m = self._limp(limp, h, x0, x1, theta_o, omega_o,
                                                       theta_m)
        self.omega_m = (theta_m - self.theta_m) / dt
        self.theta_m, self.theta_o, self.omega_o = theta_m, theta_o, omega_o
        self.saturated = saturated & ~limp
        torque = self.k * (theta_m - theta_o)
        loss = (torque / self.kt) ** 2 * self.r_winding
        self.motor_temperature += dt * (loss * self.r_thermal
                                        - (self.motor_temperature - self.ambient)) / self.tau_thermal
        self.time += dt

    def _limp(self, limp, h, x0, x1, theta_o, omega_o, theta_m):
        """Redo one substep for limp joints: no spring torque, I w' = -b w + tau_ext, solved
        exactly from (x0, x1); a limp motor follows its output."""
        tau, b, i = self.external_torque, self.damping, self.inertia
        decay = np.exp(-b * h / i)
        w_inf = tau / b
        free_w = w_inf + (x1 - w_inf) * decay
        free_theta = x0 + w_inf * h + (x1 - w_inf) * (i / b) * (1 - decay)
        theta_o = np.where(limp, free_theta, theta_o)
        omega_o = np.where(limp, free_w, omega_o)
        return theta_o, omega_o, np.where(limp, theta_o, theta_m)


    def sense(self) -> Sensors:
        torque = self.k * (self.theta_m - self.theta_o)
        current = torque / self.kt
        return Sensors(
            output_angle=self.theta_o.copy(), motor_angle=self.theta_m.copy(),
            output_velocity=self.omega_o.copy(), motor_velocity=self.omega_m.copy(),
            torque_saturated=self.saturated.copy(),
            motor_temperature=self.motor_temperature.copy(),
            board_temperature=self.ambient + 0.3 * (self.motor_temperature - self.ambient),
            current=current, voltage=self.supply - 0.05 * np.abs(current).sum() * np.ones(self.n),
        )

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
