"""The physics-backend interface behind the simulated modules, and the ideal backend.

A backend simulates N series-elastic joints: a motor (position servo under speed and torque
limits), a spring of stiffness k from motor to output, and whatever the output link is attached
to. The firmware model (`firmware.py`) only ever calls `command`, `step` and `sense`, so the
ideal backend here and the pymunk and MuJoCo backends of later issues are interchangeable.

All arrays are (N,) in module order, SI units.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..module import motor as motor_model
from ..module.motor import SeaMotors
from ..module.signals import Inertial, Sensors
from ..world.robots import RobotSpec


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

    def inertial(self) -> Inertial:
        """The motion each module's IMU feels now (by default: lying still on level ground,
        as the ideal joints' modules do, which have no world to move in)."""
        return Inertial.at_rest(self.n)

    def begin_step(self, dt: float) -> None:
        """`step(dt)`, which may still be running in a thread of its own when this returns:
        `time` is already the period's end, but nothing else of the backend may be touched
        before `finish_step()` (sim/bus/overlap.py wraps a backend so that nothing is). By default
        the whole step, at once."""
        self.step(dt)

    def finish_step(self) -> None:
        """Wait for the step that `begin_step` began, and finish it (nothing by default)."""


class SplitStep:
    """Mixed into a backend (before PhysicsBackend) whose step comes in two halves:
    `_begin(dt, wait)` starts the period's substeps, in a thread of their own unless `wait`,
    and advances `time`; `finish_step()` waits for them and takes their results in."""

    def step(self, dt: float) -> None:
        self._begin(dt, wait=True)
        self.finish_step()

    def begin_step(self, dt: float) -> None:
        self._begin(dt, wait=False)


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
        coefficients = self._discretisation(h)
        p00, p01, p10, p11, g0, g1 = coefficients
        motors = self.motors
        limp = motors.limp
        any_limp = bool(limp.any())
        load = self.external_torque / self.k
        theta_o, omega_o = self.theta_o, self.omega_o
        motors.begin()
        if any_limp or not self._compiled_period(coefficients, load, steps, h):
            for _ in range(steps):
                u = motors.drive(theta_o, h) + load
                x0, x1 = theta_o, omega_o
                theta_o, omega_o = p00 * x0 + p01 * x1 + g0 * u, p10 * x0 + p11 * x1 + g1 * u
                if any_limp:
                    theta_o, omega_o = self._limp(limp, h, x0, x1, theta_o, omega_o)
                motors.backdrive(theta_o)
            self.theta_o, self.omega_o = theta_o, omega_o
        motors.end(self.theta_o, dt)
        self.time += dt

    def _compiled_period(self, coefficients: tuple, load: np.ndarray, steps: int, h: float
                         ) -> bool:
        """The period's substeps in one compiled call (sim/module/_motor.c, the same bits as the
        loop): for joints none of which is limp, float64 arrays of one length, contiguous.
        False when it does not take them, having changed nothing."""
        motors = self.motors
        kernel = motor_model._motor
        if kernel is None or not motors._compiled(self.theta_o, self.omega_o) \
                or load.dtype is not np.dtype(float):
            return False
        theta_o, omega_o, theta_m = self.theta_o.copy(), self.omega_o.copy(), motors.theta_m.copy()
        try:  # copies: others may hold the old arrays, as after the loop's substeps
            kernel.ideal_period(theta_o, omega_o, *coefficients, load, theta_m,
                                motors._sat, motors.target, motors.velocity_ff,
                                motors.speed_limit, motors._reach, motors._limp,
                                motors.servo_rate, steps, h)
        except (BufferError, ValueError, TypeError):  # not contiguous, another length: numpy
            return False
        self.theta_o, self.omega_o, motors.theta_m = theta_o, omega_o, theta_m
        return True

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
    def _discretisation(self, h: float) -> tuple[np.ndarray, ...]:
        """(p00, p01, p10, p11, g0, g1): phi's and gamma's entries for a substep of h, each a
        contiguous (N,) array."""
        key = (h, self.k.tobytes(), self.inertia.tobytes(), self.damping.tobytes())
        if self._discretised_for != key:
            phi, gamma = damped_joint_step(self.k, self.inertia, self.damping, h)
            self._coefficients = tuple(np.ascontiguousarray(a) for a in (
                phi[:, 0, 0], phi[:, 0, 1], phi[:, 1, 0], phi[:, 1, 1], gamma[:, 0], gamma[:, 1]))
            self._discretised_for = key
        return self._coefficients


def damped_joint_step(k, inertia, damping, h: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold step of I theta'' = -b theta' + k (u - theta) over h seconds,
    for every joint: x = (theta, omega) goes to phi x + gamma u, phi (N, 2, 2), gamma (N, 2).

    phi = exp(A h), A = [[0, 1], [-k/I, -b/I]], in closed form: with s = tr(A h) / 2 and
    q^2 = s^2 - det(A h), exp(M) = e^s (c I + d (M - s I)), where c = cosh q and d = sinh q / q
    (cos and sin of |q| when q^2 < 0, the underdamped joint; 1 and 1 at q = 0). The input
    enters through gamma = A^-1 (phi - I) (0, k/I), A being invertible for k > 0."""
    k, i, b = (np.asarray(v, float) for v in (k, inertia, damping))
    k, i, b = np.broadcast_arrays(k, i, b)
    m = np.zeros(k.shape + (2, 2))
    m[..., 0, 1] = h
    m[..., 1, 0] = -k / i * h
    m[..., 1, 1] = -b / i * h
    s = (m[..., 0, 0] + m[..., 1, 1]) / 2
    q2 = s * s - (m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0])
    q = np.sqrt(np.abs(q2))
    small = q < 1e-8
    safe = np.where(small, 1.0, q)
    c = np.where(q2 >= 0, np.cosh(q), np.cos(q))
    d = np.where(small, 1.0 + q2 / 6, np.where(q2 >= 0, np.sinh(q), np.sin(q)) / safe)
    eye = np.eye(2)
    phi = np.exp(s)[..., None, None] * (c[..., None, None] * eye
                                        + d[..., None, None] * (m - s[..., None, None] * eye))
    # A^-1 = [[-b/I, -1], [k/I, 0]] / (k/I); (phi - I) (0, k/I) is k/I times phi's column 1
    col = phi[..., :, 1] - np.array([0.0, 1.0])
    gamma = np.stack([-(b / i) * col[..., 0] - col[..., 1], (k / i) * col[..., 0]], -1)
    return phi, gamma


def ideal_backend(spec: RobotSpec, physics_dt: float = 0.001) -> "IdealBackend":
    """Independent SEA joints with the module's own link as the load."""
    return IdealBackend(spec.n_modules, spring_k=spec.spring_k, inertia=spec.link_inertia,
                        damping=spec.output_damping, physics_dt=physics_dt)
