"""The hexapod's composite leg shape (section V, eq. 19)."""

from __future__ import annotations

import numpy as np

from .base import ShapeFunction


def sigmoid_leg_basis(lam: float, mu: float, link_lengths: tuple[float, float]) -> np.ndarray:
    """A leg's two-joint basis derived from the sigmoid curve of eq. (19),
    alpha(s) = A / (1 + exp(lam (s - mu))), read as the heading of the leg's centre line at arc
    length s from the leg's base: each joint turns the leg from the heading of the link before
    it to the heading of the link after it (headings taken at link midpoints, the base heading
    being 0). For a steep sigmoid whose step lies on the second link this gives the paper's
    intuitive beta = [1, -1]."""
    l1, l2 = (float(x) for x in link_lengths)
    if l1 <= 0 or l2 <= 0:
        raise ValueError(f"link lengths must be positive, not {link_lengths}")
    heading = 1.0 / (1.0 + np.exp(lam * (np.array([l1 / 2, l1 + l2 / 2]) - mu)))  # eq. (19), A = 1
    return np.array([heading[0], heading[1] - heading[0]])


class HexapodLegs(ShapeFunction):
    """theta = h(sigma) = sum_i sigma_i beta~_i   (section V), one amplitude A_i per leg.

    Joints 2i and 2i + 1 are leg i's proximal and distal pitch joints (modules 2i + 1, 2i + 2;
    the yaw joints are fixed and not on the bus); beta~_i is zero except for beta = [1, -1] (or
    a basis from `sigmoid_leg_basis`) on those two joints. Linear in sigma, J constant.
    """

    def __init__(self, n_legs: int = 6, amplitude: float | np.ndarray = 0.5,
                 beta: tuple[float, float] | np.ndarray = (1.0, -1.0)):
        if n_legs < 1:
            raise ValueError(f"n_legs must be at least 1, not {n_legs}")
        beta = np.asarray(beta, dtype=float)
        if beta.shape != (2,):
            raise ValueError(f"a leg basis has two entries (proximal, distal), got {beta.shape}")
        self.n_joints = 2 * n_legs
        self.names = tuple(f"A{i + 1}" for i in range(n_legs))
        self.basis = np.zeros((self.n_joints, n_legs))
        legs = np.arange(n_legs)
        self.basis[2 * legs, legs] = beta[0]
        self.basis[2 * legs + 1, legs] = beta[1]
        self.sigma0 = np.broadcast_to(np.asarray(amplitude, dtype=float), (n_legs,)).copy()

    def theta(self, sigma, t):
        return self.basis @ self.check_sigma(sigma)

    def jacobian(self, sigma, t):
        return self.basis.copy()

    def evaluate(self, sigma, t):
        return self.basis @ self.check_sigma(sigma), self.basis.copy()

    def jacobian_rate(self, sigma, sigma_rate, t, eps=1e-6):
        return np.zeros_like(self.basis)


class HexapodStance(ShapeFunction):
    """Eq. (19)'s legs driven by two whole-body parameters, a height H and a roll R:
    leg i's amplitude is A_i = H - R on the left legs and H + R on the right ones, so
    theta = sum_i A_i beta~_i as in `HexapodLegs`, linear in sigma = (H, R).

    With R alone compliant, J_R^T tau_ext is the right legs' load minus the left legs':
    redistribution among the legs of one side (which anti-compliance per leg amplifies, see
    docs/experiments.md) does not reach it.
    """

    def __init__(self, left: tuple[int, ...] = (0, 1, 2), n_legs: int = 6,
                 height: float = 0.5, roll: float = 0.0,
                 beta: tuple[float, float] | np.ndarray = (1.0, -1.0)):
        legs = HexapodLegs(n_legs, 0.0, beta)
        side = np.ones(n_legs)
        if not left or any(not 0 <= i < n_legs for i in left):
            raise ValueError(f"left legs must be some of 0..{n_legs - 1}, not {left}")
        side[list(left)] = -1.0
        self.n_joints = legs.n_joints
        self.names = ("H", "R")
        self.basis = legs.basis @ np.stack([np.ones(n_legs), side], axis=1)  # (2 n_legs, 2)
        self.sigma0 = np.array([height, roll], dtype=float)

    theta = HexapodLegs.theta
    jacobian = HexapodLegs.jacobian
    evaluate = HexapodLegs.evaluate
    jacobian_rate = HexapodLegs.jacobian_rate
