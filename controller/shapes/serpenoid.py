"""The serpenoid, eq. (11), and its linear shape-function form, eq. (12) (section IV-A)."""

from __future__ import annotations

import numpy as np

from .base import ShapeFunction, arc_length


class Serpenoid(ShapeFunction):
    """theta = kappa + A sin(eta s - omega t)   (eq. 11), sigma = (kappa, A).

    The whole-body amplitude A (and the offset kappa) are the parameters; eta and omega are
    fixed. J = [1, sin(eta s - omega t)] changes with t but not with sigma.
    """

    names = ("kappa", "A")

    def __init__(self, n_joints: int, eta: float = 1.5, omega: float = 1.0,
                 amplitude: float = 1.0, offset: float = 0.0):
        self.n_joints = int(n_joints)
        self.eta, self.omega = float(eta), float(omega)
        self.s = arc_length(self.n_joints)
        self.sigma0 = np.array([offset, amplitude], dtype=float)

    def carrier(self, t: float) -> np.ndarray:
        return np.sin(self.eta * self.s - self.omega * t)

    def theta(self, sigma, t):
        kappa, amplitude = self.check_sigma(sigma)
        return kappa + amplitude * self.carrier(t)  # eq. (11)

    def jacobian(self, sigma, t):
        return np.column_stack([np.ones(self.n_joints), self.carrier(t)])

    def evaluate(self, sigma, t):
        kappa, amplitude = self.check_sigma(sigma)
        c = self.carrier(t)
        return kappa + amplitude * c, np.column_stack([np.ones(self.n_joints), c])

    def jacobian_rate(self, sigma, sigma_rate, t, eps=1e-6):
        rate = -self.omega * np.cos(self.eta * self.s - self.omega * t)
        return np.column_stack([np.zeros(self.n_joints), rate])


class LinearSerpenoid(ShapeFunction):
    """theta = kappa + A1 sin(eta s) + A2 cos(eta s)   (eq. 12), sigma = (kappa, A1, A2).

    Linear in sigma with the fixed basis beta = (1, sin(eta s), cos(eta s)), so J is constant
    and shape-space admittance (eq. 9) is exactly joint-space admittance restricted to the
    basis. The travelling wave lives in the nominal parameters:
    A1(t) = A cos(omega t), A2(t) = -A sin(omega t).
    """

    names = ("kappa", "A1", "A2")

    def __init__(self, n_joints: int, eta: float = 1.5, omega: float = 1.0,
                 amplitude: float = 1.0, offset: float = 0.0):
        self.n_joints = int(n_joints)
        self.eta, self.omega = float(eta), float(omega)
        self.amplitude, self.offset = float(amplitude), float(offset)
        s = arc_length(self.n_joints)
        self.basis = np.column_stack([np.ones(self.n_joints), np.sin(self.eta * s),
                                      np.cos(self.eta * s)])

    def theta(self, sigma, t):
        return self.basis @ self.check_sigma(sigma)  # eq. (12)

    def jacobian(self, sigma, t):
        return self.basis.copy()

    def evaluate(self, sigma, t):
        return self.basis @ self.check_sigma(sigma), self.basis.copy()

    def nominal(self, t):
        a, w = self.amplitude, self.omega
        c, s = np.cos(w * t), np.sin(w * t)
        sigma = np.array([self.offset, a * c, -a * s])
        rate = np.array([0.0, -a * w * s, -a * w * c])
        accel = np.array([0.0, -a * w * w * c, a * w * w * s])
        return sigma, rate, accel

    def jacobian_rate(self, sigma, sigma_rate, t, eps=1e-6):
        return np.zeros_like(self.basis)
