"""Admittance control in shape space, eq. (9) (section III-A)."""

from __future__ import annotations

import numpy as np

from .dynamics import ShapeDynamics
from .force import ShapeForce
from .limits import ParameterLimits
from .second_order import resolve_gains


class ShapeAdmittance(ShapeDynamics):
    """M'_d (sigma_d'' - sigma_0'') + B'_d (sigma_d' - sigma_0') + K'_d (sigma_d - sigma_0) = tau'_ext
    (eq. 9), with M' = J^T M_d J, B' = J^T B_d J + J^T M_d dJ/dt, K' = J^T K_d J and
    tau' = J^T tau_ext, from the joint-space admittance gains M_d, B_d, K_d of eq. (2)
    (diagonal: one value per joint, or one for all).

    For a linear shape (eq. 5) this is joint-space admittance restricted to the shape basis.
    Only the `compliant` parameters move (their columns of J); the rest stay at sigma_0. The
    matrices change with J, so the step is Newmark's average-acceleration rule (implicit,
    second order, unconditionally stable for positive semi-definite M', B', K') with the force
    held over the step, solved in the least-squares sense: where J^T J is singular the
    parameters that no joint can feel get no acceleration instead of an infinite one.
    """

    needs_jacobian_rate = True

    def __init__(self, n_params: int, n_joints: int, *, joint_mass, joint_stiffness,
                 joint_damping=None, joint_damping_ratio=None,
                 compliant: np.ndarray | None = None, friction_offset=0.0, anti: bool = False,
                 lower=-np.inf, upper=np.inf, rcond: float = 1e-10):
        self.n_joints = int(n_joints)
        self.joint_mass, self.joint_damping, self.joint_stiffness = resolve_gains(
            self.n_joints, joint_mass, joint_stiffness, joint_damping, joint_damping_ratio)
        self.rcond = float(rcond)
        n = int(n_params)
        super().__init__(n, ShapeForce(n, compliant=compliant, offset=friction_offset, anti=anti),
                         ParameterLimits(n, lower, upper))

    def matrices(self, jacobian: np.ndarray, jacobian_rate: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M'_d, B'_d, K'_d) of eq. (9) for the given J and dJ/dt."""
        jm = jacobian.T * self.joint_mass
        return (jm @ jacobian,
                (jacobian.T * self.joint_damping) @ jacobian + jm @ jacobian_rate,
                (jacobian.T * self.joint_stiffness) @ jacobian)

    def step(self, jacobian: np.ndarray, tau_ext: np.ndarray, dt: float, sigma0: np.ndarray,
             jacobian_rate: np.ndarray | None = None) -> None:
        """Advance by dt under tau'_ext = J^T tau_ext measured now (eq. 9)."""
        if not dt > 0:
            raise ValueError(f"the step must be positive, not {dt}")
        if jacobian_rate is None:
            raise ValueError("eq. (9) needs dJ/dt (B'_d = J^T B_d J + J^T M_d dJ/dt)")
        c = self.compliant
        self.force = self.force_law(jacobian, tau_ext)
        m, b, k = self.matrices(jacobian[:, c], jacobian_rate[:, c])
        e, v = self.e[c], self.v[c]
        # the acceleration at the start of the step under the force measured now, so the force
        # is held over the step (as in the exact DMP step) rather than ramped from the last one
        a = np.linalg.lstsq(m, self.force[c] - b @ v - k @ e, rcond=self.rcond)[0]
        e_pred = e + dt * v + 0.25 * dt * dt * a
        v_pred = v + 0.5 * dt * a
        lhs = m + 0.5 * dt * b + 0.25 * dt * dt * k
        rhs = self.force[c] - b @ v_pred - k @ e_pred
        a_new = np.linalg.lstsq(lhs, rhs, rcond=self.rcond)[0]
        self.e[c] = e_pred + 0.25 * dt * dt * a_new
        self.v[c] = v_pred + 0.5 * dt * a_new
        self.e, self.v = self.limits.apply(sigma0, self.e, self.v)
