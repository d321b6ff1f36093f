"""Twisting windows for the 3-D snake, eqs. (17) and (18) (section IV-C)."""

from __future__ import annotations

import numpy as np

from .base import alternating_in_plane
from .windowed import TravellingWindowShape


class TwistedWindows(TravellingWindowShape):
    """Windowed serpenoid whose window k is rotated by phi_k out of the in-plane joints:

        theta_i = sum_k A_k cos(phi_k) g_k(s_i, t) sin(eta s_i - omega t),  i in-plane (eq. 17)
        theta_j = sum_k A_k sin(phi_k) g_k(s_j, t) sin(eta s_j - omega t),  j out-of-plane (eq. 18)

    The paper's odd joints i = 1, 3, ... (modules 1, 3, ..., joint indices 0, 2, ...) bend
    in-plane, the even ones out-of-plane; every joint sits at its own arc length, so the
    in-plane joints of an 18-module snake see the same s as the 9 joints of the planar shapes.
    sigma = (A_1..A_W, phi_1..phi_W); the controller chooses which are compliant (the paper's
    Fig. 6 makes phi_1..phi_3 compliant). Windows travel and recirculate as in eq. (13), the
    pair (A_k, phi_k) handed on together.
    """

    def __init__(self, n_joints: int = 18, eta: float = 1.5, omega: float = 0.0,
                 n_windows: int = 3, psi: float = np.pi / 6, *, amplitude: float = 1.0,
                 twist: float = 0.0, spacing: float | None = None,
                 first_centre: float | None = None, normalise: bool = True):
        in_plane = alternating_in_plane(n_joints)
        super().__init__(n_joints, eta, omega, n_windows, psi, (amplitude, twist), spacing,
                         first_centre, normalise)
        self.in_plane = in_plane
        w = n_windows
        self.names = tuple(f"A{k + 1}" for k in range(w)) + tuple(f"phi{k + 1}" for k in range(w))

    def evaluate(self, sigma, t):
        sigma = self.check_sigma(sigma)
        amp, phi = self.windows.values(sigma)
        env, c = self.windows.envelopes(t), self.carrier(t)
        cos_phi, sin_phi = np.cos(phi), np.sin(phi)
        rotate = np.where(self.in_plane[None, :], cos_phi[:, None], sin_phi[:, None])  # (K, N)
        theta = ((amp[:, None] * rotate) * env).sum(axis=0) * c  # eqs. (17), (18)
        slots = self.windows.slots
        g = env[slots].T * c[:, None]  # (N, W)
        d_phi = np.where(self.in_plane[:, None], -sin_phi[slots] * amp[slots],
                         cos_phi[slots] * amp[slots])
        return theta, np.hstack([rotate[slots].T * g, d_phi * g])
