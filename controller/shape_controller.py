"""Shape-based compliant control (section III): torques -> shape forces -> sigma_d -> theta_d."""

from __future__ import annotations

import numpy as np

from .compliance import ShapeDynamics
from .interface import Declared, torques
from .observation import Observation
from .shapes import ShapeFunction


class ShapeController(Declared):
    """One control step, as the paper's daemon loop runs it:

        F_sigma = f(J^T tau_ext)                 (eqs. 9, 10 and sections V, VI)
        sigma_d <- integrate eq. (9) or (10)     (`ShapeAdmittance` or `ShapeDMP`)
        windows recirculate                      (eq. 16)
        theta_d = h(sigma_d, t)                  (section III-A)

    With no dynamics it is the open-loop shape: theta_d = h(sigma_0(t), t). It reads the joint
    torques alone (torque-only, as the paper's controllers are).
    """

    def __init__(self, shape: ShapeFunction, dynamics: ShapeDynamics | None = None,
                 *, name: str = "", robot: str = ""):
        if dynamics is not None and dynamics.n != shape.n_params:
            raise ValueError(f"the dynamics has {dynamics.n} parameters, the shape "
                             f"{shape.n_params} {shape.names}")
        self.shape, self.dynamics = shape, dynamics
        self.name, self.robot = name, robot
        self.n_joints = shape.n_joints
        self.names = shape.names
        self.reset()

    def reset(self, t0: float = 0.0) -> np.ndarray:
        """Start at the nominal shape at t0; returns theta_d(t0)."""
        self.shape.reset()
        if self.dynamics is not None:
            self.dynamics.reset()
        self.t = float(t0)
        self._sigma0, self._sigma0_rate, _ = self.shape.nominal(self.t)
        self.shape.recirculate(self.t, self._sigma0)
        self._sigma_d = self._sigma0.copy()
        self._projected = np.zeros(self.shape.n_params)
        self._theta, self._jac = self.shape.evaluate(self._sigma_d, self.t)
        return self._theta.copy()

    def step(self, obs: Observation, dt: float) -> np.ndarray:
        """Take the observation made now (its external joint torques); return theta_d for
        t + dt."""
        return self._step(torques(obs, self.n_joints), dt)

    def _step(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """`step` on torques already checked."""
        dyn = self.dynamics
        self._projected = self._jac.T @ tau  # tau'_ext, logged even when open loop
        rate = None
        if dyn is not None and dyn.needs_jacobian_rate:
            rate = self.shape.jacobian_rate(self._sigma_d, self._sigma0_rate + dyn.v, self.t)
        t = self.t + dt
        self._sigma0, self._sigma0_rate, _ = self.shape.nominal(t)
        if dyn is None:
            sigma_d = self._sigma0
        else:
            dyn.step(self._jac, tau, dt, self._sigma0, rate)
            sigma_d = self._sigma0 + dyn.e
        wraps = self.shape.recirculate(t, sigma_d)
        if wraps:
            if dyn is not None:
                dyn.shift(lambda x: self.shape.shift(x, wraps, 0.0))
                sigma_d = self._sigma0 + dyn.e
            self._projected = self.shape.shift(self._projected, wraps, 0.0)
        self.t, self._sigma_d = t, sigma_d
        self._theta, self._jac = self.shape.evaluate(sigma_d, t)
        return self._theta.copy()

    @property
    def sigma_0(self) -> np.ndarray:
        return self._sigma0.copy()

    @property
    def sigma_d(self) -> np.ndarray:
        return self._sigma_d.copy()

    @property
    def force(self) -> np.ndarray:
        return np.zeros(self.shape.n_params) if self.dynamics is None else self.dynamics.force.copy()

    @property
    def projected(self) -> np.ndarray:
        return self._projected.copy()

    @property
    def jacobian(self) -> np.ndarray:
        """J at (sigma_d, t), the projection the next step will use."""
        return self._jac.copy()
