"""What shape admittance (eq. 9) and the shape DMP (eq. 10) share: their state and interface."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from .force import ShapeForce
from .limits import ParameterLimits


class ShapeDynamics(ABC):
    """Dynamics of the deviation e = sigma_d - sigma_0 and its rate v, driven by the shape
    force of `force_law` and held within `limits`. `force` is the last F_sigma."""

    needs_jacobian_rate = False

    def __init__(self, n_params: int, force_law: ShapeForce, limits: ParameterLimits):
        self.n = int(n_params)
        self.force_law, self.limits = force_law, limits
        self.reset()

    @property
    def compliant(self) -> np.ndarray:
        return self.force_law.compliant

    def reset(self) -> None:
        self.e = np.zeros(self.n)
        self.v = np.zeros(self.n)
        self.force = np.zeros(self.n)

    @abstractmethod
    def step(self, jacobian: np.ndarray, tau_ext: np.ndarray, dt: float, sigma0: np.ndarray,
             jacobian_rate: np.ndarray | None = None) -> None:
        """Advance by dt under the force of tau_ext measured now."""

    def shift(self, move: Callable[[np.ndarray], np.ndarray]) -> None:
        """Apply a window hand-over (eq. 16) to the per-parameter state."""
        self.e, self.v, self.force = move(self.e), move(self.v), move(self.force)
