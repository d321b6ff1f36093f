"""Limits on the shape parameters sigma_d."""

from __future__ import annotations

import numpy as np


class ParameterLimits:
    """lower <= sigma_d <= upper, per parameter; a parameter held at a limit stops there."""

    def __init__(self, n_params: int, lower: float | np.ndarray = -np.inf,
                 upper: float | np.ndarray = np.inf):
        self.lower = np.broadcast_to(np.asarray(lower, dtype=float), (n_params,)).copy()
        self.upper = np.broadcast_to(np.asarray(upper, dtype=float), (n_params,)).copy()
        if np.any(np.isnan(self.lower)) or np.any(np.isnan(self.upper)):
            raise ValueError("parameter limits must be numbers")
        if np.any(self.lower > self.upper):
            raise ValueError(f"lower limits {self.lower.tolist()} exceed upper limits "
                             f"{self.upper.tolist()}")
        self.active = bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())

    def apply(self, sigma0: np.ndarray, e: np.ndarray, v: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """Clip the deviation e = sigma_d - sigma_0 so sigma_d is within limits, and zero the
        velocity of a clipped parameter."""
        if not self.active:
            return e, v
        sigma = sigma0 + e
        clipped = np.clip(sigma, self.lower, self.upper)
        hit = clipped != sigma
        if hit.any():
            e = clipped - sigma0
            v = np.where(hit, 0.0, v)
        return e, v
