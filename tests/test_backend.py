"""The ideal SEA backend: physics checked against closed-form results."""

from __future__ import annotations

import numpy as np
import pytest

from controller.linalg import expm_batch
from sim.physics.backend import IdealBackend, damped_joint_step
from sim.module.signals import LIMP, POSITION
from sim.world.robots import SNAKE18
from sim.physics.backend import ideal_backend


def hold(be: IdealBackend, target, *, speed=6.0, torque=7.0, mode=POSITION) -> None:
    n = be.n
    be.command(np.full(n, mode), np.broadcast_to(target, (n,)), np.zeros(n),
               np.full(n, speed), np.full(n, torque))


def test_expm_matches_rotation():
    t = np.array([0.1, 1.0, 4.0])
    gen = np.zeros((3, 2, 2))
    gen[:, 0, 1], gen[:, 1, 0] = t, -t
    e = expm_batch(gen)
    assert e[:, 0, 0] == pytest.approx(np.cos(t), abs=1e-12)
    assert e[:, 0, 1] == pytest.approx(np.sin(t), abs=1e-12)


@pytest.mark.parametrize("h", [1e-3, 1e-2, 0.1])
def test_the_joints_closed_form_step_is_the_matrix_exponential(h):
    """sim's closed-form zero-order hold against controller.linalg's series expm of the
    augmented system [[A, B], [0, 0]] (independent code), over- and underdamped joints."""
    rng = np.random.default_rng(0)
    k, i, b = rng.uniform(1, 40, 50), rng.uniform(1e-4, 1e-2, 50), rng.uniform(1e-3, 2, 50)
    b[0] = 2 * np.sqrt(k[0] * i[0])  # critically damped: q = 0
    a = np.zeros((50, 3, 3))
    a[:, 0, 1], a[:, 1, 0], a[:, 1, 1], a[:, 1, 2] = 1.0, -k / i, -b / i, k / i
    e = expm_batch(a * h)
    phi, gamma = damped_joint_step(k, i, b, h)
    assert np.abs(phi - e[:, :2, :2]).max() < 1e-9 * np.abs(e[:, :2, :2]).max()
    assert np.abs(gamma - e[:, :2, 2]).max() < 1e-9 * max(1.0, np.abs(e[:, :2, 2]).max())


def test_steady_load_deflects_the_spring_by_tau_over_k():
    be = ideal_backend(SNAKE18)
    hold(be, 0.2)
    be.external_torque[:] = np.linspace(-2, 2, 18)
    be.step(2.0)
    s = be.sense()
    assert s.motor_angle == pytest.approx(0.2, abs=1e-9)
    assert s.motor_angle - s.output_angle == pytest.approx(-be.external_torque / 20.0, abs=1e-9)


def test_stiff_springs_stay_stable():
    be = IdealBackend(4, spring_k=[10, 100, 1000, 5000], inertia=2.8e-4, damping=0.01)
    hold(be, 1.0, speed=100.0, torque=30.0)
    peak = 0.0
    for _ in range(300):
        be.step(0.01)
        peak = max(peak, np.abs(be.theta_o).max())
    assert peak < 1.6 and be.theta_o == pytest.approx(1.0, abs=1e-3)


def test_speed_limit_holds_while_the_motor_drives():
    be = ideal_backend(SNAKE18)
    hold(be, 1.0, speed=2.0)
    rates = []
    for _ in range(100):
        be.step(0.01)
        rates.append(np.abs(be.omega_m).max())
    assert max(rates) == pytest.approx(2.0, abs=1e-9)
    assert be.theta_m == pytest.approx(1.0, abs=1e-6)


def test_torque_limit_holds_and_an_overload_back_drives_the_motor():
    be = ideal_backend(SNAKE18)
    hold(be, 0.0, torque=1.5)
    be.external_torque[:] = -5.0  # pushes harder than the motor can hold
    be.step(0.5)
    s = be.sense()
    assert np.abs(20.0 * (s.motor_angle - s.output_angle)) == pytest.approx(1.5, abs=1e-9)
    assert s.torque_saturated.all()
    assert (s.output_angle < -1.0).all()  # the load wins


def test_limp_output_coasts_with_viscous_decay():
    be = IdealBackend(1, spring_k=20.0, inertia=2e-4, damping=0.02)
    hold(be, 0.0, mode=LIMP)
    be.omega_o[:] = 1.0
    be.step(0.05)
    tau = 2e-4 / 0.02
    assert be.omega_o[0] == pytest.approx(np.exp(-0.05 / tau), rel=1e-9)
    assert be.theta_o[0] == pytest.approx(tau * (1 - np.exp(-0.05 / tau)), rel=1e-9)
    assert be.theta_m[0] == be.theta_o[0]


def test_same_commands_same_trajectory():
    runs = []
    for _ in range(2):
        be = ideal_backend(SNAKE18)
        traj = []
        for c in range(200):
            hold(be, 0.5 * np.sin(c / 20 + np.arange(18)))
            be.step(0.01)
            traj.append(be.theta_o.copy())
        runs.append(np.array(traj))
    assert np.array_equal(runs[0], runs[1])
