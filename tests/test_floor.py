"""The planar simulator's floor against an independent quasi-static model
(sim.physics.planar.quasistatic; docs/simulator.md, "The floor's drift").

Tolerance, fixed from the physics before this comparison: the quasi-static model leaves out
inertia, whose share of the floor's forces is about a / (mu g), the modules' acceleration
over the friction's (0.1 m/s^2 against 2.45 m/s^2 at omega = 1, about 4 %). Chipmunk's
friction also comes from an iterative solve. So the drift per wave period of the two must
agree within 10 % of the quasi-static one, as a vector (length and direction). With viscous
drag the centre of mass cannot translate at all: both must hold it within round-off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.registry import build
from controller.observation import Observation
from sim.module.signals import POSITION
from sim.physics.planar import chain, quasistatic
from sim.physics.planar.backend import PlanarBackend
from sim.world.pegs import free

N, DT = 18, 0.01
TOLERANCE = 0.10
PERIOD = 2 * math.pi


def nominal(amplitude: float, periods: float) -> np.ndarray:
    """The serpenoid's in-plane joint angles (T, 9), every DT."""
    ctl = build("serpenoid", {"amplitude": amplitude})
    theta = [ctl.reset()]
    for _ in range(int(round(periods * PERIOD / DT))):
        theta.append(ctl.step(Observation.of_torque(np.zeros(N)), DT))
    return np.array(theta)[:, 0::2]


def simulate(amplitude: float, periods: int, **world) -> tuple[np.ndarray, np.ndarray, tuple]:
    """The simulator driven open loop (no bus): the joint angles it executed and its centre
    of mass every DT, and the head link's starting pose."""
    be = PlanarBackend(free(), **world)
    head = be.world.bodies[0]
    pose = (head.position.x, head.position.y, head.angle)
    ctl = build("serpenoid", {"amplitude": amplitude})
    target = ctl.reset()
    theta, com = [be.world.joint_angles()], [be.world.centre_of_mass()]
    for k in range(int(round(periods * PERIOD / DT))):
        ramp = min(1.0, k * DT / 3.0)
        be.command(np.full(N, POSITION), ramp * target, np.zeros(N), np.full(N, 6.0),
                   np.full(N, 7.0))
        be.step(DT)
        target = ctl.step(Observation.of_torque(np.zeros(N)), DT)
        theta.append(be.world.joint_angles())
        com.append(be.world.centre_of_mass())
    return np.array(theta), np.array(com), pose


def per_period(path: np.ndarray, periods: int = 2) -> np.ndarray:
    """The mean displacement per wave period over the last `periods`."""
    n = int(round(PERIOD / DT))
    return (path[-1] - path[-1 - periods * n]) / periods


def test_chain_kinematics_match_the_simulators_bodies():
    be = PlanarBackend(free())
    theta = np.linspace(-0.8, 0.9, 9)
    be.world.pose(theta)
    sim = be.world.module_positions()
    head = be.world.bodies[0]
    ours = chain.modules(theta)
    c, s = math.cos(head.angle), math.sin(head.angle)
    ours = np.array(head.position) + ours @ np.array([[c, s], [-s, c]])
    assert np.abs(ours - sim).max() < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("amplitude", [0.5, 1.0])
def test_dry_friction_drift_agrees_with_the_quasi_static_model(amplitude):
    theta, com, pose = simulate(amplitude, 4)
    predicted = quasistatic.centre_of_mass_path(theta, pose=pose)
    assert np.abs(predicted[0] - com[0]).max() < 1e-9  # the same body, the same start
    sim, qs = per_period(com), per_period(predicted)
    assert np.linalg.norm(sim - qs) <= TOLERANCE * np.linalg.norm(qs), (sim, qs)
    assert qs[0] < 0  # tail first: the +x-pointing snake drifts towards -x


def test_viscous_drag_cannot_translate_the_centre_of_mass():
    theta, com, pose = simulate(1.0, 3, ground_friction=0.0, ground_drag=5.0)
    assert np.abs(theta[-1]).max() > 0.5  # the body really undulated
    assert np.abs(com - com[0]).max() < 1e-6
    predicted = quasistatic.centre_of_mass_path(theta, floor="viscous", pose=pose)
    assert np.abs(predicted - predicted[0]).max() < 1e-4  # exact up to the integration


@pytest.mark.slow
def test_the_drift_grows_with_amplitude_in_the_model():
    drift = [np.linalg.norm(per_period(quasistatic.centre_of_mass_path(nominal(a, 3))))
             for a in (0.3, 0.5, 1.0)]
    assert drift[0] < drift[1] < drift[2]
    # about 0.006, 0.015 and 0.04 body lengths a period (the estimate in the progress issue)
    body = 18 * 0.0639
    assert [round(d / body, 3) for d in drift] == pytest.approx([0.006, 0.015, 0.042], abs=0.002)


@pytest.mark.slow
def test_the_regularised_sleeve_law_runs_from_coulomb_to_viscous():
    theta = nominal(1.0, 3)
    coulomb = per_period(quasistatic.centre_of_mass_path(theta))
    drift = [np.linalg.norm(per_period(quasistatic.centre_of_mass_path(
        theta, floor="regularised", slip_speed=v, dt=DT))) for v in (0.0, 0.01, 0.1, 10.0)]
    assert drift[0] == pytest.approx(np.linalg.norm(coulomb), rel=1e-9)  # v_s = 0 is Coulomb
    assert drift[0] > drift[1] > drift[2] > drift[3]
    assert drift[3] < 1e-3 * drift[0]  # far above every module's speed it is viscous drag
    with pytest.raises(ValueError):
        quasistatic.centre_of_mass_path(theta, floor="regularised", slip_speed=0.01)  # no dt
