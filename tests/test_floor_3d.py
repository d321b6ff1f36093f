"""The 3-D floor (MuJoCo) against the quasi-static Coulomb model of the same body
(sim.physics.planar.quasistatic with the 3-D snake's links in the plane; docs/simulator.md, "The
two
engines' floors", issue 31).

MuJoCo's contacts are soft: a constraint with a time constant (solref, 20 ms by default). On
the free floor that softness takes most of the open-loop serpenoid's tail-first drift away,
and hardening the contacts brings it back towards the Coulomb limit that the model computes
from the joint angles the 3-D snake executed. Measured before this test was written (drift per
period, 3-D over the model): 0.27 at 20 ms, 0.63 at 2 ms, 0.86 at 0.5 ms, 0.90 at 0.25 ms,
0.94 at 0.125 ms. The test holds the two ends of that: at the default the 3-D drift is under
half the model's, and at 0.5 ms (physics step 0.25 ms) within 20 % of it, in the same
direction (tail first). What remains at 0.5 ms is the softness still left (the series above),
inertia (about 4 %, tests/test_floor.py) and the capsules' two contact points.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from controller.registry import build  # noqa: E402
from controller.observation import Observation
from sim import worlds  # noqa: E402
from sim.physics.planar import chain, quasistatic  # noqa: E402
from sim.world.robots import SNAKE18  # noqa: E402
from sim.module.signals import POSITION  # noqa: E402

N, DT, PERIOD = 18, 0.01, 2 * math.pi


def simulate(periods: int, **options) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The open-loop serpenoid on the 3-D twin of the free floor: its yaw joints' executed
    angles (j2, j4, ..., j16: j0 turns the massless head cap), its centre of mass every DT,
    and the head link's (modules 0 and 1) starting pose."""
    be = worlds.build("free3d", SNAKE18, **options)
    p = be.module_positions()[:, :2]
    pose = (*((p[0] + p[1]) / 2), math.atan2(p[0, 1] - p[1, 1], p[0, 0] - p[1, 0]))
    ctl = build("serpenoid")
    target = ctl.reset()
    theta, com = [be.joint_angles()[2::2]], [be.centre_of_mass()[:2]]
    for k in range(int(round(periods * PERIOD / DT))):
        be.command(np.full(N, POSITION), min(1.0, k * DT / 3.0) * target, np.zeros(N),
                   np.full(N, 6.0), np.full(N, 7.0))
        be.step(DT)
        target = ctl.step(Observation.of_torque(np.zeros(N)), DT)
        theta.append(be.joint_angles()[2::2])
        com.append(be.centre_of_mass()[:2])
    return np.array(theta), np.array(com), pose


def last_period(path: np.ndarray) -> np.ndarray:
    return path[-1] - path[-1 - int(round(PERIOD / DT))]


def drift_against_the_model(**options) -> tuple[np.ndarray, np.ndarray]:
    theta, com, pose = simulate(3, **options)
    model = quasistatic.centre_of_mass_path(theta, pose=pose, layout=chain.paired())
    assert np.abs(model[0] - com[0]).max() < 1e-3  # the same body at the start
    return last_period(com), last_period(model)


def test_the_paired_layout_puts_the_3d_snakes_modules_where_the_engine_has_them():
    be = worlds.build("free3d", SNAKE18, initial_joints=np.where(np.arange(N) % 2 == 0,
                                                                 np.linspace(-0.6, 0.7, N), 0.0))
    p = be.module_positions()[:, :2]
    ours = chain.modules(be.joint_angles()[2::2], layout=chain.paired())
    head = math.atan2(p[0, 1] - p[1, 1], p[0, 0] - p[1, 0])
    c, s = math.cos(head), math.sin(head)
    ours = (p[0] + p[1]) / 2 + ours @ np.array([[c, s], [-s, c]])
    assert np.abs(ours - p).max() < 1e-6


@pytest.mark.slow
def test_hardening_the_3d_contacts_brings_the_drift_to_the_coulomb_limit():
    soft, model = drift_against_the_model()
    assert model[0] < 0 and soft[0] < 0  # both tail first
    assert np.linalg.norm(soft) < 0.5 * np.linalg.norm(model), (soft, model)
    hard, model = drift_against_the_model(contact_time=0.0005)
    assert np.linalg.norm(hard - model) <= 0.2 * np.linalg.norm(model), (hard, model)
