"""Joint-space admittance control, eqs. (1) and (2) (section II-B)."""

from __future__ import annotations

import numpy as np

from .second_order import SecondOrder, resolve_gains


def pd_acceleration(theta: np.ndarray, theta_rate: np.ndarray, theta_d: np.ndarray,
                    tau_ext: np.ndarray, m, k_d, k_p) -> np.ndarray:
    """theta'' of the PD-controlled joints: m theta'' + k_d theta' + k_p (theta - theta_d)
    = tau_ext (eq. 1). On the robot this loop is the module's own servo."""
    return (tau_ext - k_d * np.asarray(theta_rate) - k_p * (np.asarray(theta) - theta_d)) / m


class JointAdmittance:
    """M_d (theta_d'' - theta_0'') + B_d (theta_d' - theta_0') + K_d (theta_d - theta_0) = tau_ext
    (eq. 2), one spring-mass-damper per joint. State: e = theta_d - theta_0 and its rate;
    stepped exactly for tau_ext held over the step."""

    def __init__(self, n_joints: int, *, mass, stiffness, damping=None, damping_ratio=None):
        self.n = int(n_joints)
        self.mass, self.damping, self.stiffness = resolve_gains(
            self.n, mass, stiffness, damping, damping_ratio)
        self._ode = SecondOrder(self.mass, self.damping, self.stiffness)
        self.reset()

    def reset(self) -> None:
        self.e = np.zeros(self.n)
        self.v = np.zeros(self.n)

    def step(self, tau_ext: np.ndarray, dt: float) -> np.ndarray:
        """Advance by dt; returns theta_d - theta_0."""
        self.e, self.v = self._ode.step(self.e, self.v, np.asarray(tau_ext, dtype=float), dt)
        return self.e

    def theta_d(self, theta0: np.ndarray) -> np.ndarray:
        return np.asarray(theta0) + self.e
