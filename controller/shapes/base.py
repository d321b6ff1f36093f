"""The shape-function interface (section III): h maps shape parameters sigma to joint angles.

A shape function gives theta = h(sigma, t) for N joints and its Jacobian J = d theta / d sigma
(eq. 7), both as numpy arrays. The controller uses J to project the measured joint torques into
shape forces (J^T tau_ext, eqs. 9 and 10) and h to turn the compliant sigma_d back into joint
setpoints (theta_d = h(sigma_d)).

Conventions (docs/controller.md, "Conventions"): joint 0 is the head; arc length s is normalised so the body
spans [0, 2 pi), joint i sitting at s_i = 2 pi i / N, so a serpenoid with eta = 1.5 carries
1.5 waves along the body.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


def arc_length(n_joints: int) -> np.ndarray:
    """s_i = i * ds with ds = 2 pi / N, the paper's s = {0, ds, 2 ds, ...} (eq. 11)."""
    if n_joints < 1:
        raise ValueError(f"n_joints must be at least 1, not {n_joints}")
    return 2.0 * np.pi * np.arange(n_joints) / n_joints


def alternating_in_plane(n_joints: int) -> np.ndarray:
    """The in-plane mask of an alternating snake's joints (index 0, 2, ...: the paper's odd
    modules), after checking that the count is even."""
    if n_joints < 2 or n_joints % 2:
        raise ValueError(f"an alternating snake has an even number of joints, not {n_joints}")
    return np.arange(n_joints) % 2 == 0


class ShapeFunction(ABC):
    """h : Sigma -> R^N, with its Jacobian and its nominal parameters sigma_0(t).

    The optional members are declared here with what a shape has when it has none: the
    wave's `omega` (rad/s) and `eta`, travelling `windows` (windows.WindowTrain), the
    `in_plane` mask of a 3-D shape's joints that bend in the floor's plane, a linear shape's
    fixed `basis`; for a held heading (controller.heading), which way a positive kappa (eq.
    11's offset) turns the body (`turning`: -1 clockwise seen from above, as the lateral
    waves turn) and after how many wave periods its shape repeats (`repeats`)."""

    names: tuple[str, ...]
    n_joints: int
    omega: float = 0.0
    eta: float | None = None
    windows = None  # windows.WindowTrain
    in_plane: np.ndarray | None = None
    basis: np.ndarray | None = None
    turning: float = -1.0
    repeats: int = 1

    def tau(self, t: float) -> float:
        """The gait clock at time t: the time itself, unless steering changed the wave's
        frequency (steering.SteeredShape)."""
        return t

    @property
    def n_params(self) -> int:
        return len(self.names)

    @abstractmethod
    def theta(self, sigma: np.ndarray, t: float) -> np.ndarray:
        """Joint angles h(sigma, t), shape (N,)."""

    @abstractmethod
    def jacobian(self, sigma: np.ndarray, t: float) -> np.ndarray:
        """J = d h / d sigma at (sigma, t), shape (N, M) (eq. 7)."""

    def evaluate(self, sigma: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(theta, J) together; shapes that share work between the two override this."""
        return self.theta(sigma, t), self.jacobian(sigma, t)

    sigma0: np.ndarray  # constant nominal parameters, unless `nominal` is overridden

    def nominal(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nominal parameters sigma_0(t) and their first and second time derivatives
        (constant `sigma0` unless a shape overrides this)."""
        z = np.zeros(self.n_params)
        return self.sigma0.copy(), z, z.copy()

    def jacobian_rate(self, sigma: np.ndarray, sigma_rate: np.ndarray, t: float,
                      eps: float = 1e-6) -> np.ndarray:
        """dJ/dt along a trajectory through sigma with velocity sigma_rate (the J-dot of
        eq. 8): dJ/dt = dJ/dt|_sigma + sum_k dJ/dsigma_k sigma_rate_k, by central differences
        (exact for shapes whose J does not change, which return zeros)."""
        sigma = np.asarray(sigma, dtype=float)
        plus = self.jacobian(sigma + eps * sigma_rate, t + eps)
        minus = self.jacobian(sigma - eps * sigma_rate, t - eps)
        return (plus - minus) / (2.0 * eps)

    def recirculate(self, t: float, sigma: np.ndarray) -> int:
        """Bring the shape's internal state to time t, given the present parameters sigma.

        Shapes whose parameters belong to travelling windows (eqs. 15 and 16) hand window
        values on when the window centres wrap; they return how many wraps happened (negative
        for a wave travelling tail to head), and the caller moves its own per-window arrays
        with `shift`. Every other shape returns 0.
        """
        return 0

    def shift(self, values: np.ndarray, n: int, fill: float | np.ndarray = 0.0) -> np.ndarray:
        """Move per-window values n windows along the body (eq. 16), `fill` entering."""
        if n != 0:
            raise ValueError(f"{type(self).__name__} has no travelling windows to shift")
        return values

    def reset(self) -> None:
        """Forget any internal state (travelling-window hand-overs)."""

    def check_sigma(self, sigma: np.ndarray) -> np.ndarray:
        sigma = np.asarray(sigma, dtype=float)
        if sigma.shape != (self.n_params,):
            raise ValueError(f"{type(self).__name__} takes {self.n_params} parameters "
                             f"{self.names}, got an array of shape {sigma.shape}")
        return sigma


class Embedded(ShapeFunction):
    """A shape on some of a robot's joints: the rest are held at zero (for example the nine
    in-plane joints of the 18-module snake, whose out-of-plane joints stay straight)."""

    def __init__(self, inner: ShapeFunction, n_joints: int, indices: np.ndarray | list[int]):
        self.inner = inner
        self.n_joints = int(n_joints)
        self.indices = np.asarray(indices, dtype=int)
        if self.indices.shape != (inner.n_joints,):
            raise ValueError(f"need {inner.n_joints} joint indices, got {self.indices.size}")
        if self.indices.min() < 0 or self.indices.max() >= n_joints:
            raise ValueError(f"joint indices must lie in 0..{n_joints - 1}")
        if np.unique(self.indices).size != self.indices.size:
            raise ValueError("joint indices repeat")
        self.names = inner.names

    @property
    def sigma0(self) -> np.ndarray:
        return self.inner.nominal(0.0)[0]

    def _place(self, inner_rows: np.ndarray) -> np.ndarray:
        out = np.zeros((self.n_joints,) + inner_rows.shape[1:])
        out[self.indices] = inner_rows
        return out

    def theta(self, sigma, t):
        return self._place(self.inner.theta(sigma, t))

    def jacobian(self, sigma, t):
        return self._place(self.inner.jacobian(sigma, t))

    def evaluate(self, sigma, t):
        theta, jac = self.inner.evaluate(sigma, t)
        return self._place(theta), self._place(jac)

    def nominal(self, t):
        return self.inner.nominal(t)

    def jacobian_rate(self, sigma, sigma_rate, t, eps=1e-6):
        return self._place(self.inner.jacobian_rate(sigma, sigma_rate, t, eps))

    def recirculate(self, t, sigma):
        return self.inner.recirculate(t, sigma)

    def shift(self, values, n, fill=0.0):
        return self.inner.shift(values, n, fill)

    def reset(self):
        self.inner.reset()


def in_plane(shape: ShapeFunction, n_modules: int = 18) -> Embedded:
    """Place a planar shape on the in-plane joints of an alternating snake: modules 1, 3, ...
    (joint indices 0, 2, ...; docs/controller.md, "Conventions")."""
    if n_modules != 2 * shape.n_joints:
        raise ValueError(f"a snake of {n_modules} modules has {n_modules // 2} in-plane joints; "
                         f"the shape has {shape.n_joints}")
    return Embedded(shape, n_modules, np.arange(0, n_modules, 2))
