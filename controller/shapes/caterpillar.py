"""A caterpillar gait for the alternating snake: the serpenoid (eq. 11) in the out-of-plane
joints, run from tail to head, over a lateral sway at half its frequency.

On a floor whose friction is the same in every direction a lateral wave barely moves the
body (docs/simulator.md). A vertical wave does not need the floor to be anisotropic: the
body rests on the wave's troughs, which stand still on the floor while the humps between
them are carried along. A wave run towards the head (omega < 0 in sin(eta s - omega t)) lays
each hump down a little ahead of where it was picked up, so the body moves the way the wave
runs (a direct wave, as a caterpillar's), at the wave speed times one minus the body's
chord-to-arc ratio if nothing slips.

Troughs in a straight line leave the body nothing to stand on sideways: lifted humps tip it
onto its side within seconds, and the vertical wave becomes a lateral one. The sway, a
lateral wave at half the vertical one's spatial and temporal frequency (so both travel
together), puts successive troughs alternately left and right of the body's axis, and the
body stands on a zigzag of contacts.
"""

from __future__ import annotations

import numpy as np

from .base import ShapeFunction, alternating_in_plane, arc_length


class CaterpillarWave(ShapeFunction):
    """theta_j = A sin(eta s_j - omega t),                       j out-of-plane (2, 4, ...)
       theta_i = S sin((eta s_i - omega t) / 2 + phase),         i in-plane (1, 3, ...)

    sigma = (A, S): the vertical wave's amplitude and the sway's. Every joint sits at its own
    arc length s = 2 pi i / N, as in eqs. (17) and (18). theta is linear in sigma, so J is the
    two carriers and does not depend on sigma.
    """

    names = ("A", "S")
    # a positive kappa turns it counter-clockwise, the other way from the lateral waves (free3d,
    # kappa = +-0.1 for 20 s: +82 and -68 deg, the estimate and the truth within 2 deg), and
    # its sway, at half the wave's frequency, repeats every two periods
    turning = 1.0
    repeats = 2

    def __init__(self, n_joints: int = 18, eta: float = 2.4, omega: float = -4.8, *,
                 amplitude: float = 0.74, sway: float = 0.39, phase: float = 0.0):
        self.in_plane = alternating_in_plane(n_joints)
        self.n_joints = int(n_joints)
        self.eta, self.omega, self.phase = float(eta), float(omega), float(phase)
        self.s = arc_length(self.n_joints)
        self.sigma0 = np.array([amplitude, sway], dtype=float)

    def carriers(self, t: float) -> np.ndarray:
        """(N, 2): the vertical carrier on out-of-plane rows, the sway's on in-plane rows."""
        wave = self.eta * self.s - self.omega * t
        return np.column_stack([np.where(self.in_plane, 0.0, np.sin(wave)),
                                np.where(self.in_plane, np.sin(wave / 2 + self.phase), 0.0)])

    def theta(self, sigma, t):
        return self.carriers(t) @ self.check_sigma(sigma)

    def jacobian(self, sigma, t):
        self.check_sigma(sigma)
        return self.carriers(t)

    def evaluate(self, sigma, t):
        basis = self.carriers(t)
        return basis @ self.check_sigma(sigma), basis

    def jacobian_rate(self, sigma, sigma_rate, t, eps=1e-6):
        wave = self.eta * self.s - self.omega * t
        return -self.omega * np.column_stack(
            [np.where(self.in_plane, 0.0, np.cos(wave)),
             np.where(self.in_plane, 0.5 * np.cos(wave / 2 + self.phase), 0.0)])
