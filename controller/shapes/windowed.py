"""The windowed serpenoid, eq. (13): independent amplitudes in travelling activation windows."""

from __future__ import annotations

import numpy as np

from .base import ShapeFunction, arc_length
from .windows import WindowTrain


def curvature_peak(eta: float, spacing: float) -> float:
    """The first window centre of the paper's experiments: on the first curvature peak of
    sin(eta s), pi / (2 eta), brought within one spacing of the head (mu_1 = pi/3 for eta = 1.5
    and three windows, as in Fig. 5)."""
    return float(np.mod(np.pi / (2.0 * eta), spacing))


class TravellingWindowShape(ShapeFunction):
    """What every shape on a travelling `WindowTrain` shares: the carrier sin(eta s - omega t),
    constant nominal parameters, and the hand-over of window values at each wrap (eq. 16).
    Subclasses implement `evaluate`."""

    def __init__(self, n_joints: int, eta: float, omega: float, n_windows: int, psi: float,
                 nominal: tuple[float, ...], spacing: float | None,
                 first_centre: float | None, normalise: bool):
        self.n_joints = int(n_joints)
        self.eta, self.omega = float(eta), float(omega)
        if self.eta == 0:
            raise ValueError("eta must be non-zero: the windows travel at omega / eta")
        self.s = arc_length(self.n_joints)
        spacing = 2.0 * np.pi / n_windows if spacing is None else spacing
        first = curvature_peak(self.eta, spacing) if first_centre is None else first_centre
        self.windows = WindowTrain(self.s, n_windows, psi, self.omega / self.eta,
                                   spacing=spacing, first_centre=first,
                                   nominal=nominal, normalise=normalise)
        self.sigma0 = np.repeat(np.asarray(nominal, dtype=float), n_windows)

    def carrier(self, t: float) -> np.ndarray:
        return np.sin(self.eta * self.s - self.omega * t)

    def theta(self, sigma, t):
        return self.evaluate(sigma, t)[0]

    def jacobian(self, sigma, t):
        return self.evaluate(sigma, t)[1]

    def recirculate(self, t, sigma):
        return self.windows.recirculate(t, self.check_sigma(sigma))

    def shift(self, values, n, fill=0.0):
        return self.windows.shift(values, n, fill)

    def reset(self):
        self.windows.reset()


class WindowedSerpenoid(TravellingWindowShape):
    """theta = A(s, t) sin(eta s - omega t)   (eq. 13), A(s, t) = sum_j A_j g_j(s, t)   (eq. 14).

    sigma = (A_1, ..., A_W). The windows travel with the wave at omega / eta and recirculate
    (eqs. 15, 16; see `windows.WindowTrain`). By default they tile the body: spacing 2 pi / W,
    which is pi / eta for the paper's W = 2 eta, the first centre on a curvature peak.
    theta is linear in sigma at each t, with J[:, j] = g_j(s, t) sin(eta s - omega t).
    """

    def __init__(self, n_joints: int, eta: float = 1.5, omega: float = 1.0,
                 n_windows: int = 3, psi: float = np.pi / 6, *, amplitude: float = 1.0,
                 spacing: float | None = None, first_centre: float | None = None,
                 normalise: bool = True):
        super().__init__(n_joints, eta, omega, n_windows, psi, (amplitude,), spacing,
                         first_centre, normalise)
        self.names = tuple(f"A{j + 1}" for j in range(n_windows))

    def evaluate(self, sigma, t):
        sigma = self.check_sigma(sigma)
        env, c = self.windows.envelopes(t), self.carrier(t)
        amplitude = self.windows.values(sigma)[0] @ env  # eq. (14)
        return amplitude * c, env[self.windows.slots].T * c[:, None]  # eq. (13)

    def quadrature(self, t: float) -> np.ndarray:
        """Each window's basis a quarter wave out of phase, g_j(s, t) cos(eta s - omega t):
        the columns onto which a contact ahead of or behind a window's crests projects with
        opposite signs (controller.compliance.directional)."""
        env = self.windows.envelopes(t)
        return env[self.windows.slots].T * np.cos(self.eta * self.s - self.omega * t)[:, None]

    def amplitude(self, sigma: np.ndarray, t: float) -> np.ndarray:
        """The envelope A(s, t) at the joints (eq. 14)."""
        return self.windows.values(self.check_sigma(sigma))[0] @ self.windows.envelopes(t)
