"""Shape functions against the paper's equations (11) to (19), derived here by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.shapes import (Embedded, HexapodLegs, LinearSerpenoid, NumericShape, Serpenoid,
                               SidewindingWindows, TwistedWindows, WindowedSerpenoid, in_plane,
                               CaterpillarWave,
                               sigmoid_leg_basis)

finite = dict(allow_nan=False, allow_infinity=False)
times = st.floats(-50, 50, **finite)


def joints_s(n):
    return np.array([2 * math.pi * i / n for i in range(n)])


@given(t=times, eta=st.floats(0.2, 4, **finite), a=st.floats(-2, 2, **finite),
       kappa=st.floats(-1, 1, **finite), omega=st.floats(-3, 3, **finite),
       n=st.integers(2, 20))
def test_eq12_equals_eq11_for_all_t(t, eta, a, kappa, omega, n):
    s = joints_s(n)
    by_hand = kappa + a * np.sin(eta * s - omega * t)  # eq. (11)
    eq11 = Serpenoid(n, eta, omega, a, kappa)
    eq12 = LinearSerpenoid(n, eta, omega, a, kappa)
    np.testing.assert_allclose(eq11.theta(eq11.sigma0, t), by_hand, atol=1e-12)
    np.testing.assert_allclose(eq12.theta(eq12.nominal(t)[0], t), by_hand, atol=1e-12)


@given(t=times)
def test_linear_serpenoid_nominal_rates_are_the_derivatives(t):
    shape = LinearSerpenoid(9, 1.5, 0.8, 1.2)
    h = 1e-5
    s_m, s_0, s_p = (shape.nominal(t + d)[0] for d in (-h, 0.0, h))
    _, rate, accel = shape.nominal(t)
    np.testing.assert_allclose(rate, (s_p - s_m) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(accel, (s_p - 2 * s_0 + s_m) / h ** 2, atol=1e-4)


def test_three_windows_start_on_the_curvature_peaks_as_in_fig5():
    shape = WindowedSerpenoid(9, eta=1.5, omega=1.0, n_windows=3, psi=math.pi / 6)
    mu = shape.windows.centres(0.0)
    np.testing.assert_allclose(mu, [math.pi / 3, math.pi, 5 * math.pi / 3])  # section IV-B
    np.testing.assert_allclose(np.abs(np.sin(1.5 * mu)), 1.0)  # |curvature| maximal
    np.testing.assert_allclose(np.cos(1.5 * mu), 0.0, atol=1e-12)


@pytest.mark.parametrize("n_windows", [3, 6, 9])
def test_window_centres_travel_at_omega_over_eta_and_stay_on_the_wave(n_windows):
    eta, omega = 1.5, 0.7
    shape = WindowedSerpenoid(9, eta, omega, n_windows)
    mu0 = shape.windows.centres(0.0)
    wrap = shape.windows.spacing / (omega / eta)
    for t in np.linspace(0.0, 0.99 * wrap, 7):  # before the first wrap: plain travel
        np.testing.assert_allclose(shape.windows.centres(t) - mu0, omega / eta * t, atol=1e-12)
    for t in np.linspace(0.0, 10 * wrap, 301) + 1e-6:
        # the carrier's phase at each centre only changes by eta * spacing at each wrap, when
        # the slot takes over the window ahead's place on the wave
        wraps = math.floor(t / wrap)
        np.testing.assert_allclose(np.sin(eta * shape.windows.centres(t) - omega * t),
                                   np.sin(eta * (mu0 - wraps * shape.windows.spacing)), atol=1e-9)


def test_static_windows_match_eq14_by_hand():
    a = np.array([0.4, 1.3, 0.8])
    shape = WindowedSerpenoid(9, 1.5, 0.0, 3, math.pi / 6, normalise=False)
    s = joints_s(9)
    psi = math.pi / 6
    centres = {math.pi / 3: a[0], math.pi: a[1], 5 * math.pi / 3: a[2]}  # Fig. 5's windows
    envelope = sum(amp * np.exp(-(s - mu) ** 2 / (2 * psi ** 2)) for mu, amp in centres.items())
    np.testing.assert_allclose(shape.theta(a, 0.0), envelope * np.sin(1.5 * s), atol=1e-13)


def test_normalised_equal_windows_give_the_nominal_envelope_at_centres():
    for w in (3, 6, 9):
        shape = WindowedSerpenoid(9, 1.5, 0.0, w, math.pi / 6, amplitude=1.0)
        psi, d = math.pi / 6, 2 * math.pi / w
        s_scale = sum(math.exp(-(k * d) ** 2 / (2 * psi ** 2)) for k in range(-40, 41))
        assert shape.windows.scale == pytest.approx(s_scale, rel=1e-14)
        mu = shape.windows.centres(0.0)
        env = sum(np.exp(-(mu - c) ** 2 / (2 * psi ** 2))
                  for c in mu[0] + d * np.arange(-40, 41)) / s_scale
        np.testing.assert_allclose(env, 1.0, atol=1e-12)


def advance(shape, sigma, t, fill):
    """What the controller does at each step: recirculate, then hand values on (eq. 16)."""
    n = shape.recirculate(t, sigma)
    return (shape.shift(sigma, n, fill) if n else sigma), n


def wrap_times(shape, n_wraps, first=1):
    w = shape.windows
    return [k * w.spacing / abs(w.speed) for k in range(first, first + n_wraps)]


@pytest.mark.parametrize("make", [
    lambda: WindowedSerpenoid(9, 1.5, 1.0, 3),
    lambda: WindowedSerpenoid(9, 1.5, 1.0, 6, first_centre=0.0),
    lambda: WindowedSerpenoid(9, 1.5, 1.0, 9, first_centre=0.0),
    lambda: WindowedSerpenoid(9, 1.5, -1.0, 3),  # tail to head
    lambda: WindowedSerpenoid(9, 2.5, 1.3, 5, psi=0.4),
    lambda: TwistedWindows(18, 1.5, 1.0, 3),
    lambda: SidewindingWindows(18, 1.38, 1.85, 6),
])
def test_theta_is_continuous_across_every_recirculation(make):
    shape = make()
    rng = np.random.default_rng(7)
    sigma = shape.sigma0 + rng.uniform(-0.6, 0.6, shape.n_params)
    fill = shape.sigma0.reshape(-1, shape.windows.n_windows)[:, 0]
    eps = 1e-9
    worst = 0.0
    first = 1 if shape.omega > 0 else 0  # a headward wave wraps at 0+: mod(-0, d) -> d
    for k, tw in enumerate(wrap_times(shape, 40, first)):
        before = shape.theta(sigma, tw - eps)
        sigma, n = advance(shape, sigma, tw + eps, fill)
        assert n == (1 if shape.omega > 0 else -1), f"wrap {k} not seen"
        worst = max(worst, np.abs(shape.theta(sigma, tw + eps) - before).max())
        sigma = sigma + rng.uniform(-0.05, 0.05, sigma.size)  # the controller moves sigma too
    assert worst < 1e-8  # rad; the wave itself moves about 2e-9 rad in 2 eps


def test_recirculation_hands_each_amplitude_to_the_next_window():
    shape = WindowedSerpenoid(9, 1.5, 1.0, 3)
    sigma = np.array([0.2, 0.5, 0.9])
    tw = wrap_times(shape, 1)[0]
    assert tw == pytest.approx(math.pi / 1.0)  # eq. (16): at t = pi / omega
    new, n = advance(shape, sigma, tw + 1e-9, fill=1.0)
    assert n == 1
    np.testing.assert_array_equal(new, [1.0, 0.2, 0.5])  # A_{k+1} <- A_k, nominal enters


def test_a_local_shape_is_passed_from_head_to_tail():
    shape = WindowedSerpenoid(9, 1.5, 1.0, 3)
    sigma = np.array([0.0, 1.0, 1.0])  # the head window flattened
    where = []
    for t in np.arange(0.0, 2.2 * math.pi, 0.05):
        sigma, _ = advance(shape, sigma, t, 1.0)
        env = shape.amplitude(sigma, t)
        where.append(shape.s[np.argmin(env)])
    assert where[0] < 1.5 and where[-1] > 4.0
    assert np.all(np.diff(where) >= -1e-12)  # the dent moves one way: tailwards


def central_jacobian(shape, sigma, t, h=1e-6):
    cols = []
    for k in range(sigma.size):
        e = np.zeros(sigma.size)
        e[k] = h
        cols.append((shape.theta(sigma + e, t) - shape.theta(sigma - e, t)) / (2 * h))
    return np.column_stack(cols)


SHAPES = {
    "serpenoid": lambda: Serpenoid(9, 1.5, 1.0),
    "linear": lambda: LinearSerpenoid(9, 1.5, 1.0),
    "w3": lambda: WindowedSerpenoid(9, 1.5, 1.0, 3),
    "w6": lambda: WindowedSerpenoid(9, 1.5, 1.0, 6, first_centre=0.0),
    "w9": lambda: WindowedSerpenoid(9, 1.5, 1.0, 9, first_centre=0.0),
    "twisted": lambda: TwistedWindows(18, 1.5, 1.0, 3),
    "sidewinding": lambda: SidewindingWindows(18, 1.38, 1.85, 6),
    "caterpillar": lambda: CaterpillarWave(18, 2.4, -4.8, phase=1.2),
    "hexapod": lambda: HexapodLegs(6, 0.5),
    "embedded": lambda: in_plane(WindowedSerpenoid(9, 1.5, 1.0, 3), 18),
}


@pytest.mark.parametrize("name", SHAPES)
@settings(max_examples=40)
@given(t=st.floats(0, 20, **finite), seed=st.integers(0, 2 ** 31))
def test_every_analytic_jacobian_matches_central_differences(name, t, seed):
    shape = SHAPES[name]()
    sigma = shape.nominal(t)[0] + np.random.default_rng(seed).uniform(-1, 1, shape.n_params)
    theta, jac = shape.evaluate(sigma, t)
    np.testing.assert_allclose(theta, shape.theta(sigma, t))
    np.testing.assert_allclose(jac, shape.jacobian(sigma, t))
    np.testing.assert_allclose(jac, central_jacobian(shape, sigma, t), atol=1e-7)


@given(t=st.floats(0, 20, **finite))
def test_serpenoid_jacobian_rate_is_the_time_derivative(t):
    shape = Serpenoid(9, 1.5, 0.9)
    h = 1e-6
    numeric = (shape.jacobian(shape.sigma0, t + h) - shape.jacobian(shape.sigma0, t - h)) / (2 * h)
    np.testing.assert_allclose(shape.jacobian_rate(shape.sigma0, np.zeros(2), t), numeric,
                               atol=1e-7)


def test_twisted_windows_rotate_the_wave_between_the_planes():
    tw = TwistedWindows(18, 1.5, 0.0, 3)
    flat = WindowedSerpenoid(18, 1.5, 0.0, 3)  # same s for every joint
    a = np.array([0.7, 1.0, 1.2])
    flat_theta = flat.theta(a, 0.0)
    odd, even = slice(0, None, 2), slice(1, None, 2)  # paper's i = 1, 3, ... / j = 2, 4, ...
    in_plane_only = tw.theta(np.concatenate([a, np.zeros(3)]), 0.0)  # phi = 0
    np.testing.assert_allclose(in_plane_only[odd], flat_theta[odd], atol=1e-14)
    np.testing.assert_allclose(in_plane_only[even], 0.0, atol=1e-14)
    rotated = tw.theta(np.concatenate([a, np.full(3, math.pi / 2)]), 0.0)  # eq. (18) only
    np.testing.assert_allclose(rotated[odd], 0.0, atol=1e-14)
    np.testing.assert_allclose(rotated[even], flat_theta[even], atol=1e-14)


def test_sidewinding_is_the_windowed_serpenoid_in_each_plane_a_quarter_period_apart():
    """In-plane joints carry eq. (13) with the A_k; out-of-plane ones carry it with the B_k on
    the same travelling windows, the wave delayed by delta: -pi/2 gives -B(s, t) cos(eta s -
    omega t), a quarter period behind."""
    side = SidewindingWindows(18, 1.38, 1.85, 6, first_centre=0.0, delta=-math.pi / 2)
    flat = WindowedSerpenoid(18, 1.38, 1.85, 6, first_centre=0.0)  # the same s and windows
    a, b = np.array([0.7, 1.0, 1.2, 0.9, 1.1, 0.8]), np.array([0.2, 0.5, 0.3, 0.4, 0.1, 0.6])
    odd, even = slice(0, None, 2), slice(1, None, 2)
    for t in (0.0, 0.4, 2.9):
        theta = side.theta(np.concatenate([a, b]), t)
        np.testing.assert_allclose(theta[odd], flat.theta(a, t)[odd], atol=1e-14)
        lift = side.windows.values(np.concatenate([a, b]))[1] @ side.windows.envelopes(t)
        np.testing.assert_allclose(theta[even], -lift[even] * np.cos(1.38 * side.s[even] - 1.85 * t),
                                   atol=1e-12)


def test_hexapod_shape_is_beta_one_minus_one_per_leg():
    legs = HexapodLegs(6, 0.5)
    sigma = np.array([0.1, 0.2, 0.3, -0.4, 0.5, 0.6])
    np.testing.assert_allclose(legs.theta(sigma, 0.0), np.repeat(sigma, 2) * np.tile([1, -1], 6))
    assert legs.n_joints == 12 and legs.names == ("A1", "A2", "A3", "A4", "A5", "A6")


def test_a_steep_sigmoid_gives_the_intuitive_leg_basis():
    # eq. (19) with the step on the second link: headings 1 then 0
    np.testing.assert_allclose(sigmoid_leg_basis(1000.0, 0.064, (0.064, 0.064)), [1, -1], atol=1e-6)
    soft = sigmoid_leg_basis(40.0, 0.064, (0.064, 0.064))
    assert 0.5 < soft[0] < 1 and -soft[0] < soft[1] < 0


def test_numeric_shape_differentiates_a_user_function():
    shape = NumericShape(lambda s, t: s[0] * np.sin(np.arange(8) + s[1] * t),
                         names=("A", "nu"), nominal=(1.0, 0.5))
    t, sigma = 1.3, np.array([0.8, 0.4])
    exact = np.column_stack([np.sin(np.arange(8) + sigma[1] * t),
                             sigma[0] * t * np.cos(np.arange(8) + sigma[1] * t)])
    np.testing.assert_allclose(shape.jacobian(sigma, t), exact, atol=1e-8)
    assert shape.n_joints == 8


def test_bad_shapes_and_parameters_are_refused_clearly():
    with pytest.raises(ValueError, match="takes 3 parameters"):
        WindowedSerpenoid(9).theta(np.ones(4), 0.0)
    with pytest.raises(ValueError, match="in-plane joints"):
        in_plane(WindowedSerpenoid(9), 16)
    with pytest.raises(ValueError, match="repeat"):
        Embedded(Serpenoid(2), 4, [1, 1])
    with pytest.raises(ValueError, match="psi"):
        WindowedSerpenoid(9, psi=0.0)
    with pytest.raises(ValueError, match="even number"):
        TwistedWindows(17)
    with pytest.raises(ValueError, match="names but"):
        NumericShape(lambda s, t: s, names=("a",), nominal=(1.0, 2.0))


def test_hexapod_stance_is_the_legs_by_height_and_roll():
    from controller.shapes import HexapodLegs, HexapodStance
    stance, legs = HexapodStance(), HexapodLegs(6, 0.0)
    h, r = 0.6, 0.1
    per_leg = np.array([h - r] * 3 + [h + r] * 3)  # legs 0-2 left
    assert np.allclose(stance.theta([h, r], 0.0), legs.theta(per_leg, 0.0))
    jac = stance.jacobian([h, r], 0.0)
    eps = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = eps
        numeric = (stance.theta(np.array([h, r]) + e, 0.0)
                   - stance.theta(np.array([h, r]) - e, 0.0)) / (2 * eps)
        assert np.allclose(jac[:, k], numeric)
    with pytest.raises(ValueError):
        HexapodStance(left=(7,))


@given(t=st.floats(0, 20, **finite))
def test_the_caterpillars_jacobian_rate_is_the_time_derivative(t):
    shape = CaterpillarWave(18, 2.4, -4.8, phase=0.7)
    h = 1e-6
    numeric = (shape.jacobian(shape.sigma0, t + h) - shape.jacobian(shape.sigma0, t - h)) / (2 * h)
    np.testing.assert_allclose(shape.jacobian_rate(shape.sigma0, np.zeros(2), t), numeric,
                               atol=1e-6)


def test_the_caterpillars_wave_and_sway_travel_together_head_ward():
    """The vertical wave on the out-of-plane joints only, the sway on the in-plane ones, both
    moving the same arc length per second towards the head when omega < 0; the sway's
    spatial period is twice the wave's, so troughs a wave apart sit on opposite sides."""
    shape = CaterpillarWave(18, 2.0, -4.0, amplitude=0.8, sway=0.3, phase=0.0)
    theta = shape.theta(shape.sigma0, 0.3)
    out_of_plane, in_plane = theta[1::2], theta[0::2]
    assert np.abs(out_of_plane).max() == pytest.approx(0.8, abs=0.05)
    assert np.abs(in_plane).max() <= 0.3 + 1e-12
    # a pattern moving at ds/dt = omega / eta: the same angles one step of arc length later
    ds = shape.s[2] - shape.s[0]  # two joints on, the same plane
    dt = ds * shape.eta / abs(shape.omega)
    now, later = shape.theta(shape.sigma0, 1.0), shape.theta(shape.sigma0, 1.0 + dt)
    np.testing.assert_allclose(later[:-2], now[2:], atol=1e-12)  # moved towards the head
    # half the frequency: one vertical wavelength along the body (12 joints at eta 1.5) the
    # wave repeats and the sway has changed sign
    shape = CaterpillarWave(18, 1.5, -4.0, amplitude=0.8, sway=0.3, phase=0.4)
    theta = shape.theta(shape.sigma0, 0.9)
    np.testing.assert_allclose(theta[13:18:2], theta[1:6:2], atol=1e-12)
    np.testing.assert_allclose(theta[12:18:2], -theta[0:6:2], atol=1e-12)
