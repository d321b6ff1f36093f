"""What a simulated world knows that the modules cannot measure: where the robot is. A backend
with a world behind it (planar or 3-D) is a `GroundTruth` beside being a `PhysicsBackend`; the
ideal joints have no world and are not one."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from .pegs import PegArray
from .progress import Progress, measure


class GroundTruth(ABC):
    """`times` and `path`: the simulated time and the centre of mass after every control
    period (lists, appended by the backend's `step`); `spec`: the robot."""

    times: list[float]
    path: list

    @abstractmethod
    def module_positions(self) -> np.ndarray:
        """The module centres now, head first: (N, 2) in the plane, (N, 3) in 3-D."""

    @abstractmethod
    def module_rotations(self) -> np.ndarray:
        """Each module's frame in the world now, head first: (N, 3, 3), columns its x (towards
        the head), y and z (up when it lies flat) axes; the IMU's axes (sim.module.signals)."""

    @abstractmethod
    def centre_of_mass(self) -> np.ndarray:
        """The whole robot's centre of mass now, m."""

    @property
    def pegs(self) -> PegArray | None:
        """The peg board the robot is on, as built (its lane cleared); None off a board."""
        return None

    def metadata(self) -> dict[str, str]:
        """What a log should keep of the world to draw it again (none by default)."""
        return {}

    def displacement(self) -> np.ndarray:
        """The centre of mass's net displacement so far, m."""
        return np.asarray(self.path[-1]) - np.asarray(self.path[0])

    def progress(self, period: float, start: float = 0.0, samples: int | None = None
                 ) -> Progress:
        """How far the robot got in the floor's plane, over whole wave periods from `start`
        (sim.world.progress), from the first `samples` samples (all with None)."""
        return measure(self.times[:samples], self.path[:samples], period, start=start,
                       body_length=self.spec.body_length)
