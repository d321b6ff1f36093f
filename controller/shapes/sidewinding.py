"""Sidewinding on travelling windows: the windowed serpenoid (eq. 13) in both joint planes of
the alternating snake, the out-of-plane wave a quarter period behind the in-plane one.

This is the gait family that snake robots built from alternating modules use on open ground
and rubble (the lateral wave sets where the body is, the vertical wave lifts the parts that
would slide and sets the rest down, so it needs no anisotropic friction). Eq. (13) is applied
as written to each plane; the windows of both planes travel together (eq. 15) and recirculate
together (eq. 16), so a window's pair (A_j, B_j) is handed on as one.
"""

from __future__ import annotations

import numpy as np

from .base import alternating_in_plane
from .windowed import TravellingWindowShape


class SidewindingWindows(TravellingWindowShape):
    """theta_i = A(s_i, t) sin(eta s_i - omega t),          i in-plane (modules 1, 3, ...)
       theta_j = B(s_j, t) sin(eta s_j - omega t + delta),  j out-of-plane (2, 4, ...)

    with A(s, t) = sum_k A_k g_k(s, t) and B(s, t) = sum_k B_k g_k(s, t) (eq. 14) on one train
    of W windows, sigma = (A_1..A_W, B_1..B_W). delta = -pi/2 puts the vertical wave a quarter
    period behind (the body then travels one way across its axis; +pi/2 the other). theta is
    linear in sigma: J[i, k] = g_k(s_i, t) sin(eta s_i - omega t) on in-plane rows and 0 on the
    others, and J[j, W + k] = g_k(s_j, t) sin(eta s_j - omega t + delta) the other way round.
    """

    def __init__(self, n_joints: int = 18, eta: float = 1.0, omega: float = 1.0,
                 n_windows: int = 3, psi: float = np.pi / 6, *, amplitude: float = 1.0,
                 lift: float = 0.3, delta: float = -np.pi / 2, spacing: float | None = None,
                 first_centre: float | None = None, normalise: bool = True):
        in_plane = alternating_in_plane(n_joints)
        super().__init__(n_joints, eta, omega, n_windows, psi, (amplitude, lift), spacing,
                         first_centre, normalise)
        self.delta = float(delta)
        self.in_plane = in_plane
        w = n_windows
        self.names = tuple(f"A{k + 1}" for k in range(w)) + tuple(f"B{k + 1}" for k in range(w))

    def carriers(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The in-plane carrier on in-plane rows (0 elsewhere) and the out-of-plane one."""
        phase = self.eta * self.s - self.omega * t
        return (np.where(self.in_plane, np.sin(phase), 0.0),
                np.where(self.in_plane, 0.0, np.sin(phase + self.delta)))

    def evaluate(self, sigma, t):
        sigma = self.check_sigma(sigma)
        amp, lift = self.windows.values(sigma)
        env = self.windows.envelopes(t)
        lateral, vertical = self.carriers(t)
        theta = (amp @ env) * lateral + (lift @ env) * vertical  # eq. (13) in each plane
        g = env[self.windows.slots].T  # (N, W)
        return theta, np.hstack([g * lateral[:, None], g * vertical[:, None]])
