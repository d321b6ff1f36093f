"""The motor side of N series-elastic modules, shared by every physics backend.

Each motor is a first-order position servo (bandwidth `servo_rate`, 1/s) toward its target
with velocity feed-forward, under a speed limit, whose angle is held within torque_limit / k of
the output so the spring never carries more than the motor can: a torque-limited motor stalls,
and an output driven harder back-drives it. A limp motor follows its output (no spring torque).
A first-order thermal model heats the winding with (torque / kt)^2 R; the firmware reads the
temperature and trips on it. The backends differ only in what the output is attached to.
"""

from __future__ import annotations

import numpy as np

from .signals import LIMP, Sensors


class SeaMotors:
    def __init__(self, n: int, *, spring_k: float | np.ndarray = 20.0, servo_rate: float = 200.0,
                 initial_angle: float | np.ndarray = 0.0, torque_constant: float = 2.3,
                 winding_resistance: float = 5.0, thermal_resistance: float = 3.0,
                 thermal_time_constant: float = 300.0, ambient: float = 25.0,
                 supply_voltage: float = 24.0) -> None:
        self.n = n
        self.k = np.broadcast_to(np.asarray(spring_k, float), (n,)).copy()
        self.servo_rate = servo_rate
        self.theta_m = np.broadcast_to(np.asarray(initial_angle, float), (n,)).copy()
        self.omega_m = np.zeros(n)
        self.mode = np.full(n, LIMP)
        self.target = self.theta_m.copy()
        self.velocity_ff = np.zeros(n)
        self.speed_limit = np.full(n, 6.0)
        self.torque_limit = np.full(n, 7.0)
        self.saturated = np.zeros(n, dtype=bool)
        self.kt, self.r_winding = torque_constant, winding_resistance
        self.r_thermal, self.tau_thermal = thermal_resistance, thermal_time_constant
        self.ambient, self.supply = ambient, supply_voltage
        self.temperature = np.full(n, ambient)
        self.begin()

    def command(self, mode, target, velocity_ff, speed_limit, torque_limit) -> None:
        self.mode = np.asarray(mode).copy()
        self.target = np.asarray(target, float).copy()
        self.velocity_ff = np.asarray(velocity_ff, float).copy()
        self.speed_limit = np.asarray(speed_limit, float).copy()
        self.torque_limit = np.asarray(torque_limit, float).copy()

    @property
    def limp(self) -> np.ndarray:
        return self.mode == LIMP

    def begin(self) -> None:
        """Start a physics step (of several substeps); the commands hold until its end."""
        self._start = self.theta_m.copy()
        self._sat = np.zeros(self.n, dtype=bool)
        self._reach = self.torque_limit / self.k
        self._limp = self.mode == LIMP
        self._any_limp = bool(np.count_nonzero(self._limp))

    def drive(self, theta_o: np.ndarray, h: float) -> np.ndarray:
        """One servo substep of h seconds against outputs at theta_o; returns theta_m."""
        vmax = self.speed_limit
        rate = np.minimum(np.maximum(self.velocity_ff + self.servo_rate * (self.target - self.theta_m),
                                     -vmax), vmax)
        free = self.theta_m + rate * h
        held = np.minimum(np.maximum(free, theta_o - self._reach), theta_o + self._reach)
        self._sat |= held != free  # the spring carries no more than the torque limit
        self.theta_m = np.where(self._limp, theta_o, held) if self._any_limp else held
        return self.theta_m

    def backdrive(self, theta_o: np.ndarray) -> np.ndarray:
        """After the outputs moved: an output that outran the limit back-drives its motor; a
        limp motor follows its output."""
        held = np.minimum(np.maximum(self.theta_m, theta_o - self._reach), theta_o + self._reach)
        self._sat |= held != self.theta_m
        self.theta_m = np.where(self._limp, theta_o, held) if self._any_limp else held
        return self.theta_m

    def end(self, theta_o: np.ndarray, dt: float) -> None:
        """Finish a physics step of dt seconds: motor speed, saturation flags, winding heat."""
        self.omega_m = (self.theta_m - self._start) / dt
        self.saturated = self._sat & ~self._limp  # the mode held since begin()
        loss = (self.torque(theta_o) / self.kt) ** 2 * self.r_winding
        self.temperature += dt * (loss * self.r_thermal
                                  - (self.temperature - self.ambient)) / self.tau_thermal

    def torque(self, theta_o: np.ndarray) -> np.ndarray:
        """What each module measures: k (motor - output)."""
        return self.k * (self.theta_m - theta_o)

    def sensors(self, theta_o: np.ndarray, omega_o: np.ndarray) -> Sensors:
        current = self.torque(theta_o) / self.kt
        return Sensors(
            output_angle=np.array(theta_o, dtype=float), motor_angle=self.theta_m.copy(),
            output_velocity=np.array(omega_o, dtype=float), motor_velocity=self.omega_m.copy(),
            torque_saturated=self.saturated.copy(), motor_temperature=self.temperature.copy(),
            board_temperature=self.ambient + 0.3 * (self.temperature - self.ambient),
            current=current, voltage=np.full(self.n, self.supply - 0.05 * np.abs(current).sum()),
        )
