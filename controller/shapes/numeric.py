"""Any user shape function h(sigma, t), with its Jacobian by central differences."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .base import ShapeFunction


class NumericShape(ShapeFunction):
    """Wrap h(sigma, t) -> (N,) into a shape function: J = d h / d sigma by central differences
    with a step scaled to each parameter, so a new robot's shape takes a few lines:

        shape = NumericShape(lambda s, t: s[0] * np.sin(np.arange(8) + s[1] * t),
                             names=("A", "nu"), nominal=(1.0, 0.5))
    """

    def __init__(self, h: Callable[[np.ndarray, float], np.ndarray], names: Sequence[str],
                 nominal: Sequence[float], *, step: float = 1e-6):
        self.h = h
        self.names = tuple(names)
        self.sigma0 = np.asarray(nominal, dtype=float)
        if self.sigma0.shape != (len(self.names),):
            raise ValueError(f"{len(self.names)} names but {self.sigma0.size} nominal values")
        theta = np.asarray(h(self.sigma0, 0.0), dtype=float)
        if theta.ndim != 1:
            raise ValueError(f"h must return a vector of joint angles, got shape {theta.shape}")
        self.n_joints = theta.size
        self.step = float(step)

    def theta(self, sigma, t):
        return np.asarray(self.h(self.check_sigma(sigma), t), dtype=float)

    def jacobian(self, sigma, t):
        sigma = self.check_sigma(sigma)
        steps = self.step * np.maximum(1.0, np.abs(sigma))
        jac = np.empty((self.n_joints, self.n_params))
        for k, dk in enumerate(steps):
            e = np.zeros(self.n_params)
            e[k] = dk
            jac[:, k] = (np.asarray(self.h(sigma + e, t)) - np.asarray(self.h(sigma - e, t))) / (2 * dk)
        return jac
