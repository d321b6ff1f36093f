"""The module's inertial sensor: what its gyro and accelerometer read of the motion the physics
gives them (`signals.Inertial`), with a real part's errors.

The part is the MPU-6000 family (InvenSense MPU-6000/6050 Product Specification rev 3.4,
2013), the errors the continuous-time model of kalibr's "IMU Noise Model" (and PX4's SIH):

    reading = truth + bias + white noise;  bias = turn-on bias + random walk

- white noise: density 0.005 deg/s/sqrt(Hz) (gyro) and 400 ug/sqrt(Hz) (accelerometer), so a
  sample dt after the last one has sigma density / sqrt(dt);
- turn-on bias: the datasheet's initial zero-rate output tolerance, +-20 deg/s per gyro axis,
  and zero-g offset, +-50 mg on x and y and +-80 mg on z, drawn uniformly for each module at
  power-on (a host calibrates the gyro's at rest; the accelerometer's stays);
- bias random walk: the datasheet gives no bias instability. We take 2e-5 rad/s^2/sqrt(Hz)
  for the gyro, ten times the walk that reaches in 100 s the 0.0012 deg/s bias instability of
  one user's Allan fit of an MPU-6050 (../shared/notes/heading-anchors.md, section 4), and
  1e-3 m/s^3/sqrt(Hz) for the accelerometer; per sample, sigma x sqrt(dt).

The readings then go to the wire at the protocol's resolution (IMU_GYRO 1e-3 rad/s and
IMU_ACCEL 2.5e-3 m/s^2 a bit, the part's 16 bits at +-2000 deg/s and +-8 g), saturating there.
The noise comes from a generator of its own, seeded: a lockstep run is the same to the bit every
time, and switching the IMU frames on or off changes no other random draw (faults, boards).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .signals import Inertial

G0 = 9.80665  # m/s^2 per g, the datasheet's unit


@dataclass(frozen=True)
class ImuErrors:
    """One part's error figures (SI units); the defaults are the MPU-6000's (module docstring).
    `perfect()` has none: the reading is the truth, to the protocol's resolution."""

    gyro_density: float = math.radians(0.005)  # rad/s/sqrt(Hz)
    gyro_walk: float = 2e-5  # rad/s^2/sqrt(Hz)
    gyro_turn_on: float = math.radians(20.0)  # rad/s, per axis, uniform in +-
    accel_density: float = 400e-6 * G0  # m/s^2/sqrt(Hz)
    accel_walk: float = 1e-3  # m/s^3/sqrt(Hz)
    accel_turn_on: tuple[float, float, float] = (0.05 * G0, 0.05 * G0, 0.08 * G0)  # m/s^2

    @classmethod
    def perfect(cls) -> "ImuErrors":
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0))


class ImuModel:
    """The IMUs of n modules: their biases, and the time of each one's last sample."""

    def __init__(self, n: int, errors: ImuErrors | None = None, seed: int = 0,
                 first_interval: float = 0.01) -> None:
        self.n = n
        self.errors = errors or ImuErrors()
        self.rng = np.random.default_rng([seed, 0x1_3E5])  # a stream of its own
        self.first_interval = first_interval  # s: what a first sample averages over
        self.power_on(np.ones(n, dtype=bool), 0.0)

    def power_on(self, mask: np.ndarray, now: float) -> None:
        """The masked modules' IMUs start afresh: new turn-on biases, no sample yet."""
        e, k = self.errors, int(np.count_nonzero(mask))
        if not hasattr(self, "gyro_bias"):
            self.gyro_bias = np.zeros((self.n, 3))
            self.accel_bias = np.zeros((self.n, 3))
            self.last = np.full(self.n, np.nan)
        self.gyro_bias[mask] = self.rng.uniform(-1, 1, (k, 3)) * e.gyro_turn_on
        self.accel_bias[mask] = self.rng.uniform(-1, 1, (k, 3)) * np.asarray(e.accel_turn_on)
        self.last[mask] = np.nan

    def sample(self, truth: Inertial, mask: np.ndarray, now: float
               ) -> tuple[np.ndarray, np.ndarray]:
        """(gyro, accelerometer) readings (n, 3) of the masked modules at `now` (module time);
        the other rows are the truth's, untouched. The biases walk over the time since each
        module's last sample, and the white noise is that interval's."""
        e, rows = self.errors, np.flatnonzero(mask)
        gyro, accel = truth.gyro.copy(), truth.specific_force.copy()
        if not len(rows):
            return gyro, accel
        dt = now - self.last[rows]
        dt = np.where(np.isfinite(dt) & (dt > 0), dt, self.first_interval)[:, None]
        draws = self.rng.standard_normal((4, len(rows), 3))
        self.gyro_bias[rows] += e.gyro_walk * np.sqrt(dt) * draws[0]
        self.accel_bias[rows] += e.accel_walk * np.sqrt(dt) * draws[1]
        gyro[rows] += self.gyro_bias[rows] + e.gyro_density / np.sqrt(dt) * draws[2]
        accel[rows] += self.accel_bias[rows] + e.accel_density / np.sqrt(dt) * draws[3]
        self.last[rows] = now
        return gyro, accel
