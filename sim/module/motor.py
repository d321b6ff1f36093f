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

from .. import compiled
from .signals import LIMP, Sensors

try:
    from . import _motor  # end and sensors compiled (sim/module/_motor.c): numpy's bits, one call
except ImportError:  # no C compiler at install: numpy does it
    _motor = None
_F64, _BOOL = np.dtype(np.float64), np.dtype(np.bool_)  # numpy's own (singleton) descriptors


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
        self._wanted = compiled.wanted()  # sim/module/_motor.c, unless SEA_SIM_NUMPY=1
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
        if self._compiled(theta_o):
            omega, saturated = np.empty(self.n), np.empty(self.n, dtype=bool)
            try:
                _motor.end(self.theta_m, self._start, theta_o, self.k, self._sat, self._limp,
                           self.temperature, omega, saturated, dt, self.kt, self.r_winding,
                           self.r_thermal, self.ambient, self.tau_thermal)
            except (BufferError, ValueError, TypeError):  # not contiguous, another length: numpy
                pass
            else:
                self.omega_m, self.saturated = omega, saturated
                return
        self.omega_m = (self.theta_m - self._start) / dt
        self.saturated = self._sat & ~self._limp  # the mode held since begin()
        loss = (self.torque(theta_o) / self.kt) ** 2 * self.r_winding
        self.temperature += dt * (loss * self.r_thermal
                                  - (self.temperature - self.ambient)) / self.tau_thermal

    def torque(self, theta_o: np.ndarray) -> np.ndarray:
        """What each module measures: k (motor - output)."""
        return self.k * (self.theta_m - theta_o)

    def _compiled(self, a: np.ndarray, b: np.ndarray | None = None) -> bool:
        """sim/module/_motor.c may take this call: built, wanted, and the arrays float64 (bool for
        the
        flags). Their lengths and contiguity it checks itself (ValueError, BufferError), and
        the caller then takes the numpy path."""
        if _motor is None or not self._wanted:
            return False
        try:
            return (a.dtype is _F64 and (b is None or b.dtype is _F64)
                    and self.theta_m.dtype is _F64 and self._start.dtype is _F64
                    and self.k.dtype is _F64 and self.temperature.dtype is _F64
                    and self.omega_m.dtype is _F64 and self._sat.dtype is _BOOL
                    and self._limp.dtype is _BOOL and self.saturated.dtype is _BOOL)
        except AttributeError:  # not numpy arrays
            return False

    def sensors(self, theta_o: np.ndarray, omega_o: np.ndarray) -> Sensors:
        if self._compiled(theta_o, omega_o):
            f, flags = np.empty((8, self.n)), np.empty(self.n, dtype=bool)
            try:
                _motor.sensors(theta_o, omega_o, self.theta_m, self.omega_m, self.saturated,
                               self.temperature, self.k, self.kt, self.ambient, self.supply,
                               f[0], f[1], f[2], f[3], flags, f[4], f[5], f[6], f[7])
            except (BufferError, ValueError, TypeError):  # not contiguous, another length: numpy
                pass
            else:
                return Sensors(output_angle=f[0], motor_angle=f[1], output_velocity=f[2],
                               motor_velocity=f[3], torque_saturated=flags,
                               motor_temperature=f[4], board_temperature=f[5], current=f[6],
                               voltage=f[7])
        current = self.torque(theta_o) / self.kt
        return Sensors(
            output_angle=np.array(theta_o, dtype=float), motor_angle=self.theta_m.copy(),
            output_velocity=np.array(omega_o, dtype=float), motor_velocity=self.omega_m.copy(),
            torque_saturated=self.saturated.copy(), motor_temperature=self.temperature.copy(),
            board_temperature=self.ambient + 0.3 * (self.temperature - self.ambient),
            current=current, voltage=np.full(self.n, self.supply - 0.05 * np.abs(current).sum()),
        )
