"""The lamprey-like CPG of Ijspeert and Crespi (2007), as modified in section VI.

Ijspeert's body CPG is a double chain of phase oscillators with amplitude dynamics,

    phase_i'  = 2 pi nu_i + sum_j r_j w_ij sin(phase_j - phase_i - lag_ij)
    r_i''     = a (a / 4 (R_i - r_i) - r_i'),

whose output drives each joint. Section VI keeps one oscillator per joint, gives all the same
frequency, and fits the amplitudes R_i to the nominal serpenoid; the joint angle is
q_i = r_i sin(phase_i). Here nearest neighbours are coupled with the lag that makes the wave
travel head to tail (the locked state is phase_i = eta s_i - omega t + c, so q is the serpenoid
of eq. 11), and the amplitude dynamics take the DMP's form M r'' + B r' + K (r - R) = F
(a critically damped choice M = 1, B = a, K = a^2 / 4 is Ijspeert's), so that "CPG with force"
can add the shape controller's amplitude force F.
"""

from __future__ import annotations

import math

import numpy as np

from ..compliance.second_order import SecondOrder, resolve_gains
from ..compliance.values import per_param


def fit_serpenoid(theta: np.ndarray, t: np.ndarray, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares fit of q_i(t) = R_i sin(p_i - omega t) + c_i to sampled joint angles
    theta (T, N) at times t (T,); returns (R, p), the amplitudes and phases at t = 0 (the
    "simple fitting procedure" of section VI)."""
    theta, t = np.asarray(theta, dtype=float), np.asarray(t, dtype=float)
    if omega == 0:
        raise ValueError("a CPG is fitted to a travelling wave: omega must be non-zero")
    if theta.ndim != 2 or theta.shape[0] != t.size or t.size < 3:
        raise ValueError(f"need samples (T, N) at T >= 3 times, got {theta.shape} and {t.shape}")
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, theta, rcond=None)
    # R sin(p - w t) = R sin p cos(w t) - R cos p sin(w t): a = -R cos p, b = R sin p
    return np.hypot(a, b), np.arctan2(b, -a)


class LampreyCPG:
    """n phase oscillators in a chain, with amplitude dynamics; output q = r sin(phase)."""

    def __init__(self, n: int, omega: float, lag, amplitude, *, coupling: float = 2.0,
                 mass=1.0, stiffness=4.0, damping=None, damping_ratio=1.0, phase0=None):
        self.n = int(n)
        if self.n < 1:
            raise ValueError(f"a CPG needs at least one oscillator, not {n}")
        self.omega = float(omega)
        self.lag = per_param("lag", lag, self.n - 1) if self.n > 1 else np.zeros(0)
        self.target = per_param("amplitude", amplitude, self.n)
        if coupling < 0:
            raise ValueError(f"coupling must be non-negative, not {coupling}")
        self.coupling = float(coupling)
        self.mass, self.damping, self.stiffness = resolve_gains(
            self.n, mass, stiffness, damping, damping_ratio)
        self._ode = SecondOrder(self.mass, self.damping, self.stiffness)
        self.phase0 = (np.concatenate([[0.0], np.cumsum(self.lag)]) if phase0 is None
                       else per_param("phase0", phase0, self.n))
        self.reset()

    def reset(self) -> None:
        self.phase = self.phase0.copy()
        self.r = self.target.copy()
        self.r_rate = np.zeros(self.n)

    def phase_rate(self, phase: np.ndarray, r: np.ndarray) -> np.ndarray:
        """phase_i' = -omega + w sum_{j = i +- 1} r_j sin(phase_j - phase_i - lag_ij)."""
        rate = np.full(self.n, -self.omega)
        if self.n > 1:
            d = phase[1:] - phase[:-1] - self.lag  # zero when locked
            w = self.coupling
            rate[:-1] += w * r[1:] * np.sin(d)  # pulled by the next oscillator
            rate[1:] -= w * r[:-1] * np.sin(d)  # and by the one before
        return rate

    def step(self, dt: float, force: np.ndarray | float = 0.0) -> np.ndarray:
        """Advance by dt (phases by RK4, amplitudes exactly with the force held); returns q.

        The phase coupling relaxes at up to 4 w r_max; RK4 is substepped so that rate times
        the substep stays below 1, well inside its stability region, for any coupling."""
        r, f = self.r, self.phase_rate
        n_sub = max(1, math.ceil(4.0 * self.coupling * float(np.abs(r).max(initial=0.0)) * dt))
        h = dt / n_sub
        phase = self.phase
        for _ in range(n_sub):
            k1 = f(phase, r)
            k2 = f(phase + 0.5 * h * k1, r)
            k3 = f(phase + 0.5 * h * k2, r)
            k4 = f(phase + h * k3, r)
            phase = phase + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.phase = phase
        e, self.r_rate = self._ode.step(self.r - self.target, self.r_rate,
                                        np.broadcast_to(force, (self.n,)), dt)
        self.r = self.target + e
        return self.output()

    def output(self) -> np.ndarray:
        return self.r * np.sin(self.phase)

    def amplitude_jacobian(self) -> np.ndarray:
        """d q_i / d r_i = sin(phase_i): the diagonal of J for the amplitude force."""
        return np.sin(self.phase)
