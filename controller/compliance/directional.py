"""Directional compliance: the shape force weighed by its direction (after Wang, Whitman,
Travers and Choset, "Directional Compliance in Obstacle-Aided Navigation for Snake Robots",
ACC 2020)."""

from __future__ import annotations

import numpy as np

from .force import ShapeForce
from .values import per_param


class DirectionalForce(ShapeForce):
    """F_sigma of section VI, F = J^T tau_ext - F_offset (`ShapeForce`), then weighed by the
    direction it pushes each amplitude and by where along the wave it comes from.

    For an amplitude in a travelling window (eq. 13), J_j = g_j(s, t) sin(eta s - omega t), so
    F_j sigma_0j < 0 is contact on the outside of that window's bends, squeezing them towards
    straight, and F_j sigma_0j > 0 contact on their inside, pulling them wider. Where a squeeze
    comes from is told by the quadrature projection G_j = sum_i g_j(s_i) cos(eta s_i - omega t)
    tau_i (`WindowedSerpenoid.quadrature`): contact on the head's side of a crest (cos > 0
    there) and on the tail's side (cos < 0) give G_j F_j of opposite signs. So

        F_dir = g_ahead  F   squeezing, G F > 0  (from ahead of the window's crests)
        F_dir = g_behind F   squeezing, G F <= 0 (from behind them)
        F_dir = g_out    F   widening

    A gain of 1 yields to that contact as eq. (10) does; 0 holds the shape against it. Behind a
    crest, the outside of a bend faces backwards, so a peg there pushes the body forwards;
    ahead of it, the bend faces forwards (docs/controller.md measures both). With no
    quadrature given (`quadrature = None`) every squeeze takes g_ahead. Gains of 1 are
    `ShapeForce`.
    """

    def __init__(self, n_params: int, nominal: np.ndarray, *, ahead: float | np.ndarray = 1.0,
                 behind: float | np.ndarray = 1.0, outward: float | np.ndarray = 1.0,
                 **force):
        super().__init__(n_params, **force)
        self.ahead = per_param("ahead", ahead, self.n)
        self.behind = per_param("behind", behind, self.n)
        self.outward = per_param("outward", outward, self.n)
        if min(self.ahead.min(), self.behind.min(), self.outward.min()) < 0:
            raise ValueError("ahead, behind and outward are gains of 0 or more, not "
                             f"{self.ahead.tolist()}, {self.behind.tolist()} and "
                             f"{self.outward.tolist()}")
        sign = np.sign(np.asarray(nominal, dtype=float))
        if sign.shape != (self.n,):
            raise ValueError(f"the nominal needs {self.n} values, got {sign.size}")
        self._nominal_sign = np.where(sign == 0, 1.0, sign)
        self.quadrature: np.ndarray | None = None  # G of this step, set by the controller

    def from_projection(self, projected: np.ndarray) -> np.ndarray:
        force = super().from_projection(projected)
        squeezing = force * self._nominal_sign < 0
        gain = self.ahead
        if self.quadrature is not None:
            gain = np.where(force * self.quadrature > 0, self.ahead, self.behind)
        return force * np.where(squeezing, gain, self.outward)
