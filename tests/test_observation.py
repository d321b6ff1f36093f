"""What a controller is handed and declares (controller.observation, controller.interface):
one observation a cycle, every member of the Controller protocol declared, the paper's
controllers torque-only."""

from __future__ import annotations

import numpy as np
import pytest

from controller.interface import DECLARED, Declared, check_controller
from controller.observation import TORQUE_ONLY, Observation
from controller.registry import available, build


@pytest.mark.parametrize("name", available())
def test_every_controller_declares_the_protocol_and_is_torque_only(name):
    ctl = build(name)
    check_controller(ctl)
    assert ctl.senses == TORQUE_ONLY
    assert isinstance(ctl.omega, float) and (ctl.mode is None or isinstance(ctl.mode, dict))
    theta = ctl.reset()
    assert np.all(np.isfinite(ctl.step(Observation.of_torque(np.zeros(ctl.n_joints)), 0.01)))
    assert theta.shape == (ctl.n_joints,)


def test_a_step_on_bare_torques_says_how_to_make_an_observation():
    ctl = build("three-windows")
    with pytest.raises(TypeError, match=r"Observation\.of_torque"):
        ctl.step(np.zeros(18), 0.01)


def test_a_torque_only_controller_steps_the_same_whatever_else_it_is_shown():
    """The IMU's readings and an estimate beside the torques change nothing of its step."""
    tau = np.random.default_rng(0).normal(0, 0.3, (200, 18))
    plain, shown = build("nine-windows"), build("nine-windows")
    plain.reset(), shown.reset()
    for t in tau:
        rich = Observation(t, readings={"gyro": np.ones((18, 3)), "accel": np.ones((18, 3))},
                           received={"gyro": np.ones(18, bool)}, chassis=object())
        assert np.array_equal(plain.step(Observation.of_torque(t), 0.01), shown.step(rich, 0.01))


def test_an_observation_names_its_readings():
    obs = Observation(np.zeros(3), readings={"gyro": np.zeros((3, 3))},
                      received={"gyro": np.array([False, True, False])})
    assert obs.has("gyro") and not obs.has("accel") and obs["gyro"].shape == (3, 3)
    with pytest.raises(KeyError, match="no reading 'accel'; it has gyro"):
        obs["accel"]


def test_a_controller_lacking_a_declared_member_is_named_before_the_loop_runs():
    class Bare:
        name, robot, n_joints, names = "bare", "snake18", 18, ("a",)

        def reset(self, t0=0.0):
            return np.zeros(18)

        def step(self, obs, dt):
            return np.zeros(18)

    with pytest.raises(TypeError, match="lacks senses, omega, dynamics, mode"):
        check_controller(Bare())

    class Fine(Declared, Bare):
        pass

    check_controller(Fine())
    assert set(DECLARED) >= {"senses", "omega", "dynamics", "mode"}
