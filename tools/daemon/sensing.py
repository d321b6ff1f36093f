"""What the control loop makes of the modules' IMUs (docs/estimation.md): the still phase that
calibrates the gyros before the modules are enabled, the estimate of where the body points at
every cycle (controller.estimation, from the bus's readings alone), which modules' IMUs it
leaves out and why, and the observation a controller steps on."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from controller.estimation import Chassis, ChassisEstimator
from controller.observation import Observation

from ..logs.channels import chassis_message, imu_message

Event = Callable[..., None]  # ControlLoop.event(kind, text, level, **extra)


class Sensing:
    """The estimator's side of one run. Without an estimator (no IMU, or a robot without a
    chain), observations carry the readings alone and `chassis` stays None."""

    def __init__(self, estimator: ChassisEstimator | None, nodes: tuple[int, ...],
                 event: Event) -> None:
        self.estimator, self.nodes, self.event = estimator, nodes, event
        self.chassis: Chassis | None = None

    @property
    def on(self) -> bool:
        return self.estimator is not None

    def still(self, fb) -> None:
        """One cycle of the still phase (the modules disabled, the robot at rest)."""
        imu = fb.received["gyro"] & fb.received["accel"]
        self.estimator.calibrate(fb["gyro"], fb["accel"], imu)

    def start(self, fb, seconds: float) -> None:
        """The still phase is over: the gyro biases and the starting tilt, or, with no IMU
        sample at all, no estimate for this run (said as an event)."""
        est = self.estimator
        try:
            self.chassis = est.start(fb.position)
        except ValueError as exc:
            self.event("imu", f"no estimate of the body's heading this run: {exc}",
                       level="warning")
            self.estimator = None
            return
        bias = np.degrees(np.linalg.norm(est.bias[est.calibrated], axis=1))
        self.event("imu", f"gyros calibrated still over {seconds:g} s on "
                   f"{self.chassis.modules} module(s): |bias| {bias.mean():.2f} deg/s mean, "
                   f"{bias.max():.2f} max; starting roll {np.degrees(self.chassis.roll):.1f}, "
                   f"pitch {np.degrees(self.chassis.pitch):.1f} deg, yaw 0",
                   modules=self.chassis.modules)

    def observe(self, fb, tau_ext: np.ndarray, dt: float) -> Observation:
        """This cycle's observation: the torques the loop trusts, every reading the modules
        sent, and the estimate updated with them."""
        est = self.estimator
        if est is not None:
            due = bool(fb.expected["gyro"].any())
            # a sample with an axis at the end of its range says too little: left out
            imu = fb.received["gyro"] & fb.received["accel"] \
                & (fb["gyro_saturated"] == 0) & (fb["accel_saturated"] == 0)
            self.chassis = est.update(fb.position, fb["gyro"], fb["accel"], imu, dt, due)
            for what, i in est.health.news:
                self.event("imu", f"node {self.nodes[i]}: its IMU " + {
                    "dead": "sends nothing: left out of the estimate",
                    "stuck": "repeats its reading to the bit: stuck, left out of the estimate",
                    "back": "is sampling again: back in the estimate"}[what],
                    level="info" if what == "back" else "warning", node=self.nodes[i])
        return Observation(tau_ext=tau_ext, readings=fb.values, received=fb.received,
                           chassis=self.chassis)

    def messages(self, fb, names: list[str]) -> list[tuple[str, dict]]:
        """The cycle's /imu and /chassis records (tools.logs.channels builds them)."""
        out = []
        if fb.expected["gyro"].any() or fb.received["gyro"].any():
            out.append(("/imu", imu_message(names, fb)))
        if self.chassis is not None:
            out.append(("/chassis", chassis_message(self.chassis)))
        return out
