"""The obstacle-aided gait (issue 30): directional compliance, the stall detector and the
unjamming turn, each against values worked out here; and a daemon run that shows the gait
sees only the loop's feedback."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from controller.compliance import ShapeForce
from controller.compliance.directional import DirectionalForce
from controller.obstacle import ObstacleAided
from controller.registry import build
from controller.shapes import WindowedSerpenoid
from controller.steering import SteeredController
from controller.unjam import Periodicity, Unjam
from controller.observation import TORQUE_ONLY, Observation


def test_directional_force_weighs_each_direction_as_documented():
    law = DirectionalForce(4, np.ones(4), ahead=0.5, behind=0.25, outward=2.0, offset=0.1)
    projected = np.array([-1.0, -1.0, 1.0, 0.1])  # F = projected - 0.1
    law.quadrature = np.array([-3.0, 3.0, 1.0, 0.0])
    f = projected - 0.1
    # a squeeze from ahead of a crest (G F > 0): g_ahead; from behind (G F < 0): g_behind;
    # widening: g_out; F = 0 exactly: nothing to weigh
    np.testing.assert_array_equal(law.from_projection(projected),
                                  [0.5 * f[0], 0.25 * f[1], 2.0 * f[2], 0.0])
    law.quadrature = None  # no quadrature: every squeeze takes g_ahead
    np.testing.assert_array_equal(law.from_projection(projected)[:2], 0.5 * f[:2])


def test_directional_force_with_unit_gains_is_the_papers_force():
    rng = np.random.default_rng(0)
    plain = ShapeForce(6, offset=0.02)
    law = DirectionalForce(6, -np.ones(6), ahead=1.0, behind=1.0, outward=1.0, offset=0.02)
    for _ in range(20):
        p = rng.normal(size=6)
        law.quadrature = rng.normal(size=6)
        np.testing.assert_array_equal(law.from_projection(p), plain.from_projection(p))


def test_a_squeeze_is_towards_zero_whatever_the_nominals_sign():
    law = DirectionalForce(2, np.array([1.0, -1.0]), ahead=0.0, behind=0.0, outward=1.0)
    # +1 on a negative amplitude pushes it towards zero: a squeeze, so weighed 0
    np.testing.assert_array_equal(law.from_projection(np.array([1.0, 1.0])), [1.0, 0.0])
    with pytest.raises(ValueError, match="gains of 0 or more"):
        DirectionalForce(2, np.ones(2), ahead=-1.0)


def test_the_quadrature_basis_is_the_jacobian_a_quarter_wave_on():
    """g_j sin(phi) and g_j cos(phi): at every joint and time, the squares of the two columns
    add up to g_j squared (the windows' envelopes)."""
    shape = WindowedSerpenoid(9, eta=1.0, omega=1.0, n_windows=6)
    for t in (0.0, 0.7, 3.1, 11.0):
        shape.recirculate(t, shape.sigma0)
        jac, quad = shape.jacobian(shape.sigma0, t), shape.quadrature(t)
        env = shape.windows.envelopes(t)[shape.windows.slots].T
        np.testing.assert_allclose(jac ** 2 + quad ** 2, env ** 2, atol=1e-12)
        phase = shape.eta * shape.s - shape.omega * t
        np.testing.assert_allclose(quad, env * np.cos(phase)[:, None], atol=1e-12)


def test_periodicity_is_zero_for_repeating_torques_and_one_for_unrelated_ones():
    dt, period = 0.01, 2.0
    rng = np.random.default_rng(1)
    t = np.arange(0, 12.0, dt)
    pattern = rng.normal(size=(int(period / dt), 5))
    same, noise = Periodicity(5, period, memory=1.0), Periodicity(5, period, memory=1.0)
    for k in range(len(t)):
        q_same = same.update(pattern[k % len(pattern)], dt)
        q_noise = noise.update(rng.normal(size=5), dt)
    assert same.ready and q_same == 0.0
    assert q_noise == pytest.approx(1.0, abs=0.2)


def test_periodicity_starts_as_moving_and_restarts_on_a_new_step_length():
    p = Periodicity(3, 1.0)
    for _ in range(100):  # one period recorded, nothing to compare yet: "moving"
        assert p.update(np.ones(3), 0.01) == 1.0 and p.elapsed == 0.0
    for _ in range(50):
        p.update(np.ones(3), 0.01)
    assert p.q == 0.0 and not p.ready  # they repeat, but only half a memory is compared
    p.update(np.ones(3), 0.02)
    assert p.q == 1.0 and p.elapsed == 0.0
    with pytest.raises(ValueError, match="period"):
        Periodicity(3, 0.0)


def test_unjam_turns_while_stalled_and_lets_go_once_moving_with_hysteresis():
    dt, period = 0.01, 1.0
    u = Unjam(4, period, memory=0.5, stuck_below=0.1, moving_above=0.3, turn=0.3,
              turn_rate=0.2, relax=1.0)
    rng = np.random.default_rng(2)
    pattern = rng.normal(size=(100, 4))
    kappas, stuck = [], []
    for k in range(600):  # a repeating pattern: the body stays where it is
        kappas.append(u.update(pattern[k % 100], dt))
        stuck.append(u.stuck)
    first = stuck.index(True)
    assert u.stalls == 1 and first + 1 == 150  # after one period recorded and one memory
    ramp = np.diff(kappas[first:first + 100])
    np.testing.assert_allclose(ramp[:99], 0.2 * dt)  # builds at turn_rate ...
    assert max(kappas) == pytest.approx(0.3)  # ... up to turn
    for _ in range(300):  # torques that no longer repeat: moving again
        u.update(rng.normal(size=4), dt)
    assert not u.stuck and abs(u.kappa) < 0.3 * np.exp(-1)  # relaxed with T_back
    for k in range(800):  # stalled again: the turn goes the other way
        u.update(pattern[k % 100], dt)
    assert u.stalls == 2 and u.kappa == pytest.approx(-0.3)
    with pytest.raises(ValueError, match="stuck_below < moving_above"):
        Unjam(4, period, stuck_below=0.5, moving_above=0.3)


def test_a_preferred_side_turns_every_stall_that_way():
    """A held heading's say (Unjam.prefer): two stalls in a row both turn towards -kappa,
    where without it they alternate."""
    dt, period = 0.01, 1.0
    u = Unjam(4, period, memory=0.5, turn=0.3, turn_rate=0.2, relax=1.0)
    u.prefer = -1.0
    rng = np.random.default_rng(2)
    pattern = rng.normal(size=(100, 4))
    ends = []
    for _ in range(2):
        for k in range(800):  # stalled
            u.update(pattern[k % 100], dt)
        ends.append(u.kappa)
        for _ in range(300):  # moving again
            u.update(rng.normal(size=4), dt)
    assert u.stalls == 2 and ends == [pytest.approx(-0.3), pytest.approx(-0.3)]


def test_the_gait_adds_the_turn_to_the_in_plane_joints_only():
    ctl = build("obstacle-aided")
    ctl.reset()
    ctl.unjam.update = lambda tau, dt: 0.25  # a turn held, to see where it goes
    plain = build("obstacle-aided", {"turn": 0.0})
    plain.reset()
    rng = np.random.default_rng(4)
    for _ in range(50):
        tau = rng.normal(0, 0.2, 18)
        a, b = ctl.step(Observation.of_torque(tau), 0.01), plain.step(Observation.of_torque(tau), 0.01)
    np.testing.assert_allclose(a[0::2] - b[0::2], 0.25, atol=1e-12)
    assert np.all(a[1::2] == 0)


def test_the_gait_takes_steering_and_sees_only_torques_and_time():
    """It is a shape controller, so the command channel steers it; and its step takes what the
    loop gives every controller (controller.interface), an observation and dt, of which it
    reads the torques alone: it is torque-only."""
    assert list(inspect.signature(ObstacleAided.step).parameters) == ["self", "obs", "dt"]
    assert build("obstacle-aided").senses == TORQUE_ONLY
    st = SteeredController(build("obstacle-aided"))
    assert set(st.steering.values) >= {"kappa", "omega", "amplitude"}
    st.command({"omega": -1.0})
    for _ in range(300):
        st.step(Observation.of_torque(np.zeros(18)), 0.01)
    assert st.steering.values["omega"] == -1.0 and st.steering.tau(st.t) < 3.0


def test_bad_constants_name_the_key():
    with pytest.raises(ValueError, match="omega"):
        build("obstacle-aided", {"omega": 0.0})
    with pytest.raises(ValueError, match="stuck_below"):
        build("obstacle-aided", {"stuck_below": 0.5, "moving_above": 0.2})


def test_the_gaits_run_is_the_same_when_the_world_cannot_be_read(monkeypatch):
    """A daemon run on the free floor, where the torques repeat and the unjamming turn starts,
    twice: as usual, then with every ground-truth reading of the simulated world raising and
    the host given no world at all. The setpoints are the same bit for bit."""
    from sim.world.ground_truth import GroundTruth
    from sim.physics.planar import PlanarBackend
    from tools.daemon import embedded
    from tools.daemon.embedded import Embedded
    from tools.daemon.session import Session, run_session

    def run() -> tuple[np.ndarray, int]:
        ctl = build("obstacle-aided")
        sent = []
        step = ctl.step
        ctl.step = lambda obs, dt: sent.append(step(obs, dt)) or sent[-1]
        s = run_session(Session(ctl, sim=Embedded("free"), duration=18.0, ramp=2.0))
        assert s["exit"] == 0, s["reason"]
        return np.array(sent), ctl.unjam.stalls

    seeing, stalls = run()
    assert stalls >= 1  # the turn was part of the run

    def unreadable(*args, **kwargs):
        raise AssertionError("the controller's run read the simulator's ground truth")

    for name in ("centre_of_mass", "module_positions", "external_torque", "spring_torque",
                 "frame", "progress", "displacement", "solid_poses"):
        if hasattr(PlanarBackend, name) or hasattr(GroundTruth, name):
            monkeypatch.setattr(PlanarBackend, name, unreadable)
    monkeypatch.setattr(embedded, "_ground_truth", lambda modules: None)
    with pytest.raises(AssertionError, match="ground truth"):
        PlanarBackend.centre_of_mass(None)  # what a reading would now meet
    blind, blind_stalls = run()
    assert blind_stalls == stalls
    np.testing.assert_array_equal(blind, seeing)
