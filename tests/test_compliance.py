"""Joint admittance (eqs. 1, 2), shape admittance (eq. 9) and the shape DMP (eq. 10), checked
against closed-form solutions worked out here and against each other."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.compliance import (JointAdmittance, SecondOrder, ShapeAdmittance, ShapeDMP,
                                   pd_acceleration, resolve_gains)
from controller.shape_controller import ShapeController
from controller.shapes import LinearSerpenoid, WindowedSerpenoid
from controller.observation import Observation

finite = dict(allow_nan=False, allow_infinity=False)


def step_response(m, b, k, f, t):
    """e(t) of m e'' + b e' + k e = f from rest, by hand for each damping regime."""
    wn, zeta = math.sqrt(k / m), b / (2 * math.sqrt(k * m))
    if zeta < 1:
        wd = wn * math.sqrt(1 - zeta ** 2)
        shape = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    elif zeta == 1:
        shape = 1 - np.exp(-wn * t) * (1 + wn * t)
    else:
        r1 = -wn * (zeta - math.sqrt(zeta ** 2 - 1))
        r2 = -wn * (zeta + math.sqrt(zeta ** 2 - 1))
        shape = 1 + (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r1 - r2)
    return f / k * shape


@pytest.mark.parametrize("m,b,k", [(1.0, 0.4, 4.0), (0.05, 2 * math.sqrt(0.05 * 5), 5.0),
                                   (0.05, 3.0, 5.0)])
@pytest.mark.parametrize("dt", [0.001, 0.01])
def test_exact_step_matches_the_closed_form_step_response(m, b, k, dt):
    ode = SecondOrder(np.array([m]), np.array([b]), np.array([k]))
    e, v = np.zeros(1), np.zeros(1)
    n = int(round(3.0 / dt))
    out = []
    for _ in range(n):
        e, v = ode.step(e, v, np.array([0.7]), dt)
        out.append(e[0])
    np.testing.assert_allclose(out, step_response(m, b, k, 0.7, dt * np.arange(1, n + 1)),
                               atol=1e-11)


@settings(max_examples=60)
@given(m=st.floats(0.01, 1.0, **finite), k=st.floats(0.1, 1000.0, **finite),
       zeta=st.floats(0.0, 2.0, **finite), dt=st.sampled_from([0.001, 0.002, 0.01]))
def test_the_integrator_never_gains_energy_for_gains_a_user_would_try(m, k, zeta, dt):
    ode = SecondOrder(*resolve_gains(1, m, k, damping_ratio=zeta))
    e, v = np.ones(1), np.zeros(1)
    energy = 0.5 * k
    for _ in range(2000):
        e, v = ode.step(e, v, np.zeros(1), dt)
        now = 0.5 * m * v[0] ** 2 + 0.5 * k * e[0] ** 2
        assert now <= energy * (1 + 1e-9) + 1e-12
        energy = now


def dmp3(**kw):
    base = dict(mass=0.05, stiffness=np.array([2.0, 5.0, 8.0]), damping_ratio=1.0)
    base.update(kw)
    return ShapeDMP(3, **base)


def run(dmp, jac, tau, seconds=6.0, dt=0.01, sigma0=np.ones(3)):
    for _ in range(int(round(seconds / dt))):
        dmp.step(jac, tau, dt, sigma0)
    return sigma0 + dmp.e


JAC = np.array([[1.0, 0.2, 0.0], [0.3, 1.0, 0.1], [0.0, 0.4, 1.0], [0.5, 0.0, 0.2]])
TAU = np.array([0.3, -0.2, 0.5, 0.1])


def test_dmp_returns_to_sigma0_when_the_force_is_zero():
    dmp = dmp3()
    dmp.e = np.array([0.5, -0.3, 0.2])
    np.testing.assert_allclose(run(dmp, JAC, np.zeros(4)), np.ones(3), atol=1e-6)


def test_dmp_settles_at_sigma0_plus_k_inverse_f_under_a_constant_force():
    offset = np.array([0.05, -0.02, 0.0])
    dmp = dmp3(friction_offset=offset)
    force = JAC.T @ TAU - offset  # F_sigma = J^T tau_ext - F_offset (section VI)
    np.testing.assert_allclose(run(dmp, JAC, TAU), 1.0 + force / np.array([2.0, 5.0, 8.0]),
                               atol=1e-6)


def test_anti_compliance_moves_sigma_the_other_way():
    gravity = np.array([0.1, 0.1, -0.1])
    compliant = run(dmp3(gravity=gravity), JAC, TAU) - 1.0
    anti = run(dmp3(gravity=gravity, anti=True), JAC, TAU) - 1.0
    expected = -(JAC.T @ TAU - gravity) / np.array([2.0, 5.0, 8.0])  # F = F_g - J^T tau
    np.testing.assert_allclose(anti, expected, atol=1e-6)
    np.testing.assert_allclose(anti, -compliant, atol=1e-6)


def test_gravity_feed_forward_cancels_the_standing_load():
    standing = JAC.T @ TAU  # what the joints feel in the nominal stance
    np.testing.assert_allclose(run(dmp3(gravity=standing, anti=True), JAC, TAU), np.ones(3),
                               atol=1e-9)


def test_only_the_compliant_parameters_move():
    got = run(dmp3(compliant=np.array([True, False, True])), JAC, TAU)
    assert got[1] == 1.0 and got[0] != 1.0 and got[2] != 1.0


def test_limits_hold_sigma_and_stop_it_there():
    dmp = dmp3(lower=0.9, upper=np.array([1.05, 1.05, 1.05]))
    got = run(dmp, JAC, 10 * np.array([-0.3, 0.0, 0.5, -0.1]))  # F = (-3.5, 2, 4.8)
    np.testing.assert_array_equal(got, [0.9, 1.05, 1.05])


def test_dmp_gains_reject_what_cannot_be_integrated():
    with pytest.raises(ValueError, match="mass must be positive"):
        ShapeDMP(3, mass=0.0, stiffness=1.0, damping=1.0)
    with pytest.raises(ValueError, match="exactly one"):
        ShapeDMP(3, mass=1.0, stiffness=1.0, damping=1.0, damping_ratio=1.0)
    with pytest.raises(ValueError, match="give one value or 3"):
        ShapeDMP(3, mass=1.0, stiffness=[1.0, 2.0], damping=1.0)
    with pytest.raises(ValueError, match="finite"):
        ShapeDMP(3, mass=1.0, stiffness=math.nan, damping=1.0)


def torque_at(t, n=9):
    """A smooth external torque, different on every joint."""
    i = np.arange(n)
    return 0.4 * np.sin(0.9 * t + i) + 0.2 * np.cos(2.3 * t - 0.5 * i)


@pytest.mark.parametrize("omega", [0.0, 1.0])
def test_eq9_for_a_linear_shape_equals_joint_admittance_projected_on_the_basis(omega):
    m, k, zeta, dt = 0.01, 1.0, 0.7, 0.001
    shape = LinearSerpenoid(9, 1.5, omega, 1.0)
    adm = ShapeAdmittance(3, 9, joint_mass=m, joint_stiffness=k, joint_damping_ratio=zeta)
    ctl = ShapeController(shape, adm)
    joint = JointAdmittance(9, mass=m, stiffness=k, damping_ratio=zeta)
    basis = shape.basis
    projector = basis @ np.linalg.solve(basis.T @ basis, basis.T)
    ctl.reset()
    worst, scale = 0.0, 0.0
    for step in range(3000):
        t = step * dt
        tau = torque_at(t)
        theta_d = ctl.step(Observation.of_torque(tau), dt)
        e_joint = joint.step(tau, dt)  # eq. (2): theta_d - theta_0 in joint space
        theta_0 = shape.theta(shape.nominal(t + dt)[0], t + dt)
        worst = max(worst, np.abs((theta_d - theta_0) - projector @ e_joint).max())
        scale = max(scale, np.abs(e_joint).max())
    assert scale > 0.1
    assert worst < 2e-5 * scale  # the two integrators agree to second order in dt (3e-6)


def test_eq9_matrices_are_the_projected_joint_gains():
    rng = np.random.default_rng(3)
    jac, jdot = rng.normal(size=(9, 3)), rng.normal(size=(9, 3))
    md, bd, kd = rng.uniform(0.1, 1, 9), rng.uniform(0.1, 1, 9), rng.uniform(0.1, 1, 9)
    adm = ShapeAdmittance(3, 9, joint_mass=md, joint_stiffness=kd, joint_damping=bd)
    m, b, k = adm.matrices(jac, jdot)
    np.testing.assert_allclose(m, jac.T @ np.diag(md) @ jac)
    np.testing.assert_allclose(b, jac.T @ np.diag(bd) @ jac + jac.T @ np.diag(md) @ jdot)
    np.testing.assert_allclose(k, jac.T @ np.diag(kd) @ jac)


def test_eq9_stays_finite_when_jtj_is_singular():
    jac = np.column_stack([np.ones(9), np.ones(9)])  # two parameters the joints cannot tell apart
    adm = ShapeAdmittance(2, 9, joint_mass=0.01, joint_stiffness=1.0, joint_damping_ratio=1.0)
    joint = JointAdmittance(9, mass=0.01, stiffness=1.0, damping_ratio=1.0)
    for step in range(2000):
        tau = np.full(9, 0.3 * math.sin(0.002 * step))
        adm.step(jac, tau, 0.001, np.zeros(2), np.zeros_like(jac))
        e = joint.step(tau, 0.001)
    assert np.all(np.isfinite(adm.e))
    np.testing.assert_allclose(jac @ adm.e, e, rtol=1e-3)  # the shape the joints see is right
    assert adm.e[0] == pytest.approx(adm.e[1])  # and split evenly (least squares)


def test_joint_admittance_on_the_pd_plant_settles_at_the_two_springs_in_series():
    kp, kd, m = 20.0, 1.0, 0.02  # eq. (1): the module's own loop
    adm = JointAdmittance(3, mass=0.01, stiffness=np.array([1.0, 2.0, 4.0]), damping_ratio=1.0)
    theta0 = np.array([0.1, -0.2, 0.3])
    tau = np.array([0.2, -0.4, 0.1])
    theta, rate, dt = theta0.copy(), np.zeros(3), 1e-4
    for _ in range(40000):
        theta_d = adm.theta_d(theta0)
        accel = pd_acceleration(theta, rate, theta_d, tau, m, kd, kp)
        rate = rate + dt * accel
        theta = theta + dt * rate
        adm.step(tau, dt)
    np.testing.assert_allclose(theta, theta0 + tau / np.array([1.0, 2.0, 4.0]) + tau / kp,
                               atol=1e-6)


def test_three_window_push_lowers_the_windows_it_touches():
    """Fig. 5 in miniature: torque against the wave near the head lowers A1 and A2 and leaves
    A3 nearly where it was; released, all return to 1."""
    shape = WindowedSerpenoid(9, 1.5, 0.0, 3)
    ctl = ShapeController(shape, ShapeDMP(3, mass=0.05, stiffness=5.0, damping_ratio=1.0))
    theta = ctl.reset()
    push = np.zeros(9)
    at = [1, 2, 4, 5]  # near the head and in the middle, clear of the tail window
    push[at] = -0.8 * np.sign(theta[at])  # against the bend
    for _ in range(300):
        ctl.step(Observation.of_torque(push), 0.01)
    a = ctl.sigma_d
    assert a[0] < 0.8 and a[1] < 0.95 and abs(a[2] - 1) < 0.02
    assert np.all(ctl.force[:2] < 0) and np.allclose(ctl.projected, ctl.jacobian.T @ push)
    for _ in range(300):
        ctl.step(Observation.of_torque(np.zeros(9)), 0.01)
    np.testing.assert_allclose(ctl.sigma_d, 1.0, atol=1e-3)


def test_travelling_windows_carry_their_compliant_state_across_wraps():
    shape = WindowedSerpenoid(9, 1.5, 1.0, 3)
    ctl = ShapeController(shape, ShapeDMP(3, mass=0.05, stiffness=5.0, damping_ratio=1.0))
    prev = ctl.reset()
    rng = np.random.default_rng(1)
    jumps = []
    for step in range(2000):  # 20 s: six wraps
        theta = ctl.step(Observation.of_torque(rng.normal(0, 0.5, 9)), 0.01)
        jumps.append(np.abs(theta - prev).max())
        prev = theta
    # a 10 ms step of a wave at 1 rad/s with amplitudes near 1 moves a joint by about 0.01 rad;
    # the compliant amplitudes add a little; a wrap must add nothing visible
    assert max(jumps) < 0.05, max(jumps)
    assert shape.windows.epoch == 6


@settings(max_examples=30)
@given(m=st.floats(0.001, 1.0, **finite), k=st.floats(0.1, 1000.0, **finite),
       zeta=st.floats(0.0, 2.0, **finite), dt=st.sampled_from([0.001, 0.01]))
def test_eq9_integrator_stays_bounded_for_stiff_joint_gains(m, k, zeta, dt):
    shape = LinearSerpenoid(9, 1.5, 0.0, 1.0)
    adm = ShapeAdmittance(3, 9, joint_mass=m, joint_stiffness=k, joint_damping_ratio=zeta)
    adm.e = np.array([0.1, 0.5, -0.3])
    jac, rate = shape.basis, np.zeros_like(shape.basis)
    mk = adm.matrices(jac, rate)
    energy0 = 0.5 * adm.e @ mk[2] @ adm.e
    for _ in range(1000):
        adm.step(jac, np.zeros(9), dt, np.zeros(3), rate)
        energy = 0.5 * adm.v @ mk[0] @ adm.v + 0.5 * adm.e @ mk[2] @ adm.e
        assert energy <= energy0 * (1 + 1e-9)
