"""The CPG baselines of section VI: fitting, phase locking, amplitudes and the amplitude force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.compliance import ShapeDMP
from controller.cpg import LampreyCPG, fit_serpenoid
from controller.registry import build
from controller.observation import Observation


def serpenoid_samples(n=9, eta=1.5, omega=1.0, a=1.0, count=50):
    s = 2 * math.pi * np.arange(n) / n
    t = np.linspace(0, 2 * math.pi / omega, count, endpoint=False)
    return a * np.sin(eta * s[None, :] - omega * t[:, None]), t, s


def test_fit_recovers_the_serpenoid_amplitudes_and_phases():
    theta, t, s = serpenoid_samples(a=0.8)
    amplitude, phase = fit_serpenoid(theta, t, 1.0)
    np.testing.assert_allclose(amplitude, 0.8, atol=1e-12)
    np.testing.assert_allclose(np.exp(1j * phase), np.exp(1j * 1.5 * s), atol=1e-12)


def test_the_cpg_phase_locks_to_the_configured_lag():
    lag = 1.5 * 2 * math.pi / 9  # eta * ds: the wave travels head to tail
    rng = np.random.default_rng(5)
    cpg = LampreyCPG(9, 1.0, lag, 1.0, coupling=2.0, phase0=rng.uniform(-math.pi, math.pi, 9))
    for _ in range(6000):  # 60 s at 100 Hz
        cpg.step(0.01)
    diff = np.angle(np.exp(1j * (np.diff(cpg.phase) - lag)))
    np.testing.assert_allclose(diff, 0.0, atol=1e-4)
    # and the phases turn at the common frequency: phase_i' = -omega when locked
    before = cpg.phase.copy()
    cpg.step(0.01)
    np.testing.assert_allclose((cpg.phase - before) / 0.01, -1.0, atol=1e-6)


def test_the_cpg_controller_output_matches_the_fitted_serpenoid():
    ctl = build("cpg")
    theta, t, s = serpenoid_samples(count=200)
    dt = t[1] - t[0]
    out = [ctl.reset()[0::2]]
    for _ in range(199):
        out.append(ctl.step(Observation.of_torque(np.zeros(18)), dt)[0::2])
    np.testing.assert_allclose(np.array(out), theta, atol=1e-9)
    assert np.all(ctl.step(Observation.of_torque(np.zeros(18)), dt)[1::2] == 0.0)  # out-of-plane joints straight


def test_a_disturbed_amplitude_returns_to_the_fitted_value():
    ctl = build("cpg")
    ctl.cpg.r[3] = 0.3
    for _ in range(600):
        ctl.step(Observation.of_torque(np.zeros(18)), 0.01)
    np.testing.assert_allclose(ctl.sigma_d, 1.0, atol=1e-4)


def test_cpg_with_force_has_the_nine_window_amplitude_dynamics():
    """The forced amplitudes obey M r'' + B r' + K (r - R) = sin(phase) tau - F_offset,
    exactly what a shape DMP with J = diag(sin phase) does (section VI)."""
    ctl = build("cpg-force", {"friction_offset": 0.02})
    dmp = ShapeDMP(9, mass=0.05, stiffness=5.0, damping_ratio=1.0, friction_offset=0.02)
    ctl.reset()
    rng = np.random.default_rng(2)
    for _ in range(500):
        tau = rng.normal(0, 0.4, 18)
        jac = np.diag(ctl.cpg.amplitude_jacobian())
        dmp.step(jac, tau[0::2], 0.01, np.ones(9))
        ctl.step(Observation.of_torque(tau), 0.01)
        np.testing.assert_allclose(ctl.projected, jac.T @ tau[0::2], atol=1e-15)
    np.testing.assert_allclose(ctl.sigma_d, 1.0 + dmp.e, atol=1e-12)
    assert np.abs(dmp.e).max() > 0.01  # the force did move the amplitudes


def test_plain_cpg_ignores_torques():
    ctl = build("cpg")
    ctl.reset()
    for _ in range(100):
        ctl.step(Observation.of_torque(np.full(18, 0.5)), 0.01)
    np.testing.assert_allclose(ctl.sigma_d, 1.0, atol=1e-12)


def test_cpg_refuses_what_it_cannot_fit():
    with pytest.raises(ValueError, match="omega"):
        build("cpg", {"omega": 0.0})
    with pytest.raises(ValueError, match="T >= 3"):
        fit_serpenoid(np.zeros((2, 9)), np.zeros(2), 1.0)


@pytest.mark.parametrize("coupling,steps", [(2.0, 6000), (50.0, 1000), (500.0, 300)])
def test_phase_locking_is_stable_for_any_coupling_at_100_hz(coupling, steps):
    lag = 1.5 * 2 * math.pi / 9
    cpg = LampreyCPG(9, 1.0, lag, 1.0, coupling=coupling,
                     phase0=np.random.default_rng(1).uniform(-1, 1, 9))
    for _ in range(steps):  # the slowest chain mode relaxes at about 0.24 w per second
        cpg.step(0.01)
    assert np.all(np.isfinite(cpg.phase))
    np.testing.assert_allclose(np.angle(np.exp(1j * (np.diff(cpg.phase) - lag))), 0.0, atol=1e-4)
