"""The simulated world's samples for a run's log and live view: `/world` (module centres, the
centre of mass, and the solids' poses that the writer turns into `/scene`), taken by the daemon
from its embedded simulator, or by `sea sim --live` from its own."""

from __future__ import annotations

import numpy as np

from .channels import joints_message

WORLD_RATE = 10.0  # Hz: the world's samples in a log (and the live scene's frame rate)


def world_message(backend, phase: str = "run") -> dict:
    """One `/world` sample of a simulated world now (sim.world.ground_truth.GroundTruth)."""
    world = {"modules": backend.module_positions().round(5).tolist(),
             "com": backend.centre_of_mass().round(5).tolist(), "phase": phase}
    if hasattr(backend, "solid_poses"):  # for /scene (the writer takes them out of /world)
        world["poses"] = backend.solid_poses().round(5).tolist()
    return world


class SimFeed:
    """`sea sim --live`: the world and the modules' own sensing at WORLD_RATE of simulated
    time, into a log or live view (`tools.logs.run_log.McapLog`), called after each physics step."""

    def __init__(self, log, backend, names: list[str]):
        self.log, self.backend, self.names = log, backend, names
        self._next = 0.0

    def __call__(self) -> None:
        b = self.backend
        t = b.time
        if t + 1e-9 < self._next:
            return
        self._next = t + 1.0 / WORLD_RATE
        s = b.sense()
        deflection = np.asarray(s.motor_angle) - np.asarray(s.output_angle)
        self.log.write("/joints", t, joints_message(
            self.names, {"position": s.output_angle, "deflection": deflection,
                         "torque": b.motors.torque(s.output_angle)}, None, "run"))
        self.log.write("/world", t, world_message(b))
