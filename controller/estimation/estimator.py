"""Where the body is pointing: the virtual chassis's roll, pitch and yaw, from what comes over
the bus alone (every module's joint angle, gyro and accelerometer). It runs on the host, in the
control loop (docs/estimation.md).

A complementary filter, in three parts:

1. Start-up, still: each module's gyro bias is its mean reading (the MPU-6000's turn-on bias is
   up to 20 deg/s); the tilt is where the mean specific force points; the yaw starts at 0, the
   heading the robot was put down in.
2. At every IMU sample, the gyros: module i's frame in the world is the chassis's times its
   frame in the chassis, R_wi = R_wc R_ci, and R_ci comes from the joint angles (chain.py,
   chassis.py). A sample is the module's mean angular velocity w_i since its last one, dt ago
   (an IMU averages its internal samples down to its output rate), so its gyro turns R_wi by
   exp(w_i dt), bias removed, and
       R_wc(k) = R_wc(k-1) R_ci(k-1) exp(w_i dt) R_ci(k)^T,
   one estimate of the chassis's turn per module. Their mean (the rotation nearest their sum,
   after leaving out those far from it: a failing part) is the turn. The shape's own motion, which the gyros see, is
   taken out exactly by the kinematics, and what the kinematics get wrong does not accumulate:
   each module's terms telescope.
3. Every cycle, the accelerometers: the modules' mean specific force in the chassis frame is the
   centroid's acceleration less gravity, and the centroid's acceleration is small on average,
   so it points up. The tilt is pulled towards it with a time constant `tilt_tau` (a Mahony
   correction about horizontal axes: it never touches the yaw), only while the mean force is
   within `gate` of g.

Why not an EKF (the ReUSnake estimator's choice): the gyro part is exact kinematics averaged
over eighteen sensors, and the one correction left is gravity's direction, whose error is the
gait's own acceleration, not white noise; an EKF would need that modelled as a process noise to
be tuned, and would add nothing the yaw can use, since no sensor here observes the yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import rotations as so3
from .chain import SnakeChain
from .chassis import body_heading, virtual_chassis
from .health import ImuHealth

G = 9.81


@dataclass(frozen=True)
class Chassis:
    """The estimate after a cycle: the chassis's roll, pitch and yaw (rad; yaw unwrapped,
    from the heading the robot started in) and their rates (rad/s), its frame in the world,
    and how many modules' IMUs made it."""

    roll: float
    pitch: float
    yaw: float
    roll_rate: float
    pitch_rate: float
    yaw_rate: float
    rotation: np.ndarray  # (3, 3) the chassis in the world
    modules: int
    heading: float = 0.0  # rad, unwrapped: where the body points along itself (body_heading)

    def as_dict(self) -> dict:
        return {"roll": self.roll, "pitch": self.pitch, "yaw": self.yaw,
                "roll_rate": self.roll_rate, "pitch_rate": self.pitch_rate,
                "yaw_rate": self.yaw_rate, "heading": self.heading, "modules": self.modules}


class ChassisEstimator:
    """The complementary filter of the module docstring, for one snake chain."""

    def __init__(self, chain: SnakeChain, *, tilt_tau: float = 2.0, gate: float = 0.15,
                 outlier: float = 0.02, present: np.ndarray | None = None) -> None:
        self.chain = chain
        self.tilt_tau, self.gate, self.outlier = tilt_tau, gate, outlier
        self.health = ImuHealth(chain.n, present)
        self.bias = np.zeros((chain.n, 3))
        self.calibrated = np.zeros(chain.n, dtype=bool)
        self._still: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.rotation: np.ndarray | None = None  # R_wc, once calibrated
        self._x: np.ndarray | None = None
        self.t = 0.0
        # each module's anchor: its frame in the chassis at its last sample, and that time
        self._anchor = np.tile(np.eye(3), (chain.n, 1, 1))
        self._anchored = np.full(chain.n, np.nan)
        self._last_sample = np.nan  # the time of the last cycle with samples
        self._angles = (0.0, 0.0, 0.0)
        self._heading = 0.0
        self._axes = np.zeros(3)  # the modules' mean x axis in the chassis frame
        self._updates = 0
        self.last: Chassis | None = None

    # ------------------------------------------------------------------ start-up
    def calibrate(self, gyro: np.ndarray, accel: np.ndarray, fresh: np.ndarray) -> None:
        """One still cycle's IMU readings, towards the biases and the starting tilt."""
        self._still.append((np.asarray(gyro, float), np.asarray(accel, float),
                            np.asarray(fresh, bool) & self.health.present))

    def start(self, joints: np.ndarray) -> Chassis:
        """End the still phase: the gyro biases, and the chassis's frame at the start (its
        tilt from the accelerometers, yaw 0). Raises ValueError without a single sample."""
        if not self._still:
            raise ValueError("no still samples to calibrate the gyros from")
        gyro = np.stack([g for g, _, _ in self._still])
        accel = np.stack([a for _, a, _ in self._still])
        fresh = np.stack([f for _, _, f in self._still])
        counts = fresh.sum(axis=0)
        if not counts.any():
            raise ValueError("no module sent an IMU sample while still")
        seen = counts > 0
        self.calibrated = seen  # the modules whose gyro biases were measured
        self.bias[seen] = (gyro * fresh[..., None]).sum(axis=0)[seen] / counts[seen, None]
        force = (accel * fresh[..., None]).sum(axis=0)
        r_ci, x = self._body(joints)
        up = (r_ci[seen] @ (force[seen] / counts[seen, None])[..., None])[..., 0].mean(axis=0)
        roll = math.atan2(up[1], up[2])
        pitch = math.atan2(-up[0], math.hypot(up[1], up[2]))
        self.rotation = so3.from_euler_zyx(roll, pitch, 0.0)
        self._x, self.t = x, 0.0
        self._anchor[:] = r_ci
        self._anchored[:] = np.where(seen, 0.0, np.nan)
        self._last_sample = 0.0
        self._angles = (roll, pitch, 0.0)
        self._axes = r_ci[:, :, 0].mean(axis=0)
        self._heading = body_heading(self.rotation @ self._axes)
        self.last = self._chassis(int(seen.sum()))
        self._still = []
        return self.last

    @property
    def started(self) -> bool:
        return self.rotation is not None

    # ------------------------------------------------------------------ every cycle
    def update(self, joints: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
               fresh: np.ndarray, dt: float, due: bool = True) -> Chassis:
        """The estimate after a cycle of dt s: joint angles (n,), gyro and accelerometer
        readings (n, 3) in the modules' frames, `fresh` the modules whose IMU sample is this
        cycle's (`due`: samples were due at all). Between samples (an imu_divider above 1)
        the chassis holds its last orientation; the next sample turns it over the whole
        span."""
        if not self.started:
            raise RuntimeError("calibrate and start the estimator while the robot is still first")
        use = self.health.update(gyro, accel, fresh, due)
        self.t += dt
        r_ci, x = self._body(joints)
        if use.any():
            # the modules sampled at the last sampling time too: their turns cover one span
            k = np.flatnonzero(use & (self._anchored == self._last_sample))
            if len(k):
                w = np.asarray(gyro, dtype=float)[k] - self.bias[k]
                span = self.t - self._last_sample
                steps = self._anchor[k] @ so3.exp(w * span) @ np.swapaxes(r_ci[k], 1, 2)
                self.rotation = self.rotation @ self._robust_mean(steps)
            self._anchor[use] = r_ci[use]
            self._anchored[use] = self.t
            self._last_sample = self.t
            self._tilt(r_ci, np.asarray(accel, dtype=float), use, dt)
        self._x = x
        self._axes = r_ci[:, :, 0].mean(axis=0)
        self._updates += 1
        if self._updates % 100 == 0:  # the products' rounding, taken out now and then
            self.rotation = so3.orthonormal(self.rotation)
        self.last = self._chassis(int(np.count_nonzero(use)), dt)
        return self.last

    def _body(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R_ci (n, 3, 3): each module's frame in the chassis's, the chassis's x axis in
        the chain's root frame), from the joint angles."""
        rot, centres = self.chain.frames(joints)
        r_hc, _ = virtual_chassis(rot, centres, self._x)
        return np.einsum("ji,njk->nik", r_hc, rot), r_hc[:, 0]

    def _robust_mean(self, turns: np.ndarray) -> np.ndarray:
        """The mean rotation of the modules' estimates of the chassis's turn (k, 3, 3): the
        rotation nearest their sum (the chordal mean; for estimates this close, the geodesic
        mean to the rounding), leaving out those `outlier` rad or more from the others."""
        mean = so3.nearest(turns.sum(axis=0))
        if len(turns) <= 2:
            return mean
        # |R - M|_F = 2 sqrt(2) sin(angle / 2): under `outlier` apart, about that angle
        apart = ((turns - mean) ** 2).sum(axis=(1, 2))
        far = apart >= 2.0 * self.outlier ** 2
        if not far.any():
            return mean  # all agree (the common case)
        near = ~far
        return so3.nearest(turns[near].sum(axis=0)) if near.any() else mean

    def _tilt(self, r_ci: np.ndarray, accel: np.ndarray, use: np.ndarray, dt: float) -> None:
        """Pull the tilt towards the mean specific force (module docstring, 3)."""
        if not use.any() or self.tilt_tau <= 0:
            return
        k = np.flatnonzero(use)
        force = np.einsum("kij,kj->i", r_ci[k], accel[k]) / len(k)
        size = math.sqrt(force @ force)
        if not abs(size - G) < self.gate * G:
            return
        measured = force / size
        up = self.rotation[2]  # the world's up in the chassis frame: R_wc^T e_z
        gain = min(1.0, dt / self.tilt_tau)
        self.rotation = self.rotation @ so3.exp1(gain * so3.cross(measured, up))

    def _chassis(self, modules: int, dt: float = 0.0) -> Chassis:
        roll, pitch, yaw = so3.euler1(self.rotation)
        before = self._angles
        yaw = before[2] + so3.wrap(yaw - before[2])
        now = (roll, pitch, yaw)
        rates = tuple((a - b) / dt for a, b in zip(now, before)) if dt > 0 else (0.0,) * 3
        self._angles = now
        h = body_heading(self.rotation @ self._axes)
        self._heading += so3.wrap(h - self._heading)
        return Chassis(*now, *rates, self.rotation.copy(), modules, self._heading)
