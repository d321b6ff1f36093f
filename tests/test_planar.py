"""The planar world (pymunk): locomotion among pegs, ground truth, pushes, determinism, pictures."""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
import pytest

from controller.registry import build
from controller.observation import Observation
from sim.module.signals import POSITION
from sim.physics.planar import PegArray, PlanarBackend, Push, free, lattice, random_board
from sim.world.pegs import parse_board as parse_world

BODY = 18 * 0.0639  # m
N = 18


@contextmanager
def enabled_over_the_bus(channel: str, backend: PlanarBackend):
    """18 simulated modules on `backend`, and an enabled ModuleGroup talking to them."""
    from sea_modules import ModuleGroup
    from sea_modules.bus import open_bus
    from sim.bus.server import SimulatedModules

    # lockstep: simulated time waits for the host, so the host waits for every feedback
    with open_bus(channel) as bus, SimulatedModules(bus, "snake18", backend=backend), \
            ModuleGroup(channel, range(1, 19), feedback_timeout=1.0) as group:
        group.discover(strict=True)
        group.enable()
        yield group


def drive(backend: PlanarBackend, seconds: float, controller: str = "serpenoid",
          ramp: float = 3.0, dt: float = 0.01, constants: dict | None = None) -> None:
    """Open-loop commands straight to the backend (no bus): the wave's amplitude ramped in over
    `ramp` seconds, as a careful operator starts a snake among pegs."""
    ctl = build(controller, constants)
    theta = ctl.reset()
    for k in range(int(round(seconds / dt))):
        scale = min(1.0, k * dt / ramp) if ramp else 1.0
        backend.command(np.full(N, POSITION), scale * theta, np.zeros(N), np.full(N, 6.0),
                        np.full(N, 7.0))
        backend.step(dt)
        theta = ctl.step(Observation.of_torque(np.zeros(N)), dt)


def test_without_pegs_the_serpenoid_hardly_moves():
    be = PlanarBackend(free())
    cycles = 5
    drive(be, cycles * 2 * math.pi)
    per_cycle = np.linalg.norm(be.displacement()) / BODY / cycles
    assert per_cycle < 0.1, per_cycle  # the isotropic sleeve: no pegs, no progress


def test_in_a_lattice_the_serpenoid_goes_forward_head_first():
    be = PlanarBackend(lattice(0.25, "hex"))
    drive(be, 5 * 2 * math.pi)
    dx, dy = be.displacement()
    assert dx > 0.5 * BODY and abs(dy) < dx  # +x is where the head points
    m = be.world.module_positions()
    assert m[0, 0] > m[-1, 0]  # still head first
    assert be.last.peg_contacts >= 0 and be.progress(2 * math.pi, 3.0).cycles_per_m < 10


def test_reported_torque_is_the_spring_torque_through_the_bus(channel):
    be = PlanarBackend(lattice(0.25, "hex"))
    sampled = []  # the physics' own spring torque when each SYNC is answered
    real_step = be.step

    def step(dt):
        sampled.append(be.spring_torque().copy())
        real_step(dt)

    be.step = step
    ctl = build("serpenoid")
    with enabled_over_the_bus(channel, be) as g:
        theta = ctl.reset()
        reported = []
        for k in range(300):
            fb = g.cycle(min(1.0, k / 100) * theta)
            reported.append(fb.torque.copy())
            theta = ctl.step(Observation.of_torque(np.zeros(N)), 0.01)
    reported, sampled = np.array(reported[1:]), np.array(sampled[1:len(reported)])
    assert np.abs(sampled).max() > 0.3  # the joints did work
    np.testing.assert_allclose(reported, sampled, atol=0.5e-3 + 1e-9)  # 1e-3 N m per count
    # and the backend's figure is pymunk's own spring: stiffness x (rest - joint angle)
    np.testing.assert_allclose(be.world.spring_torque(), be.spring_torque()[0::2], atol=1e-9)


def test_held_still_the_springs_balance_the_external_torque():
    mu = np.zeros(N)
    mu[0] = 1e4  # the head clamped, everything behind it frictionless
    be = PlanarBackend(free(), ground_friction=mu, spring_damping=1.0)
    be.world.add_push(Push(9, (0.0, 1.0), 0.5, 30.0))
    be.command(np.full(N, POSITION), np.zeros(N), np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
    for _ in range(1000):
        be.step(0.01)
    ext = be.external_torque()
    tail = np.asarray(be.world.bodies[9].position)
    lever = be.world.joint_positions()[:, 0] - tail[0]  # the push is along +y
    np.testing.assert_allclose(ext[0::2], -lever * 1.0, atol=1e-5)  # torque of the push
    np.testing.assert_allclose(be.spring_torque(), -ext, rtol=0.01, atol=1e-3)  # = -external


def test_a_peg_pushes_back_on_the_link_that_presses_on_it():
    x4 = PlanarBackend(free()).world.link_positions()[4, 0]
    peg = PegArray(np.array([[x4, 0.0254 + 0.03 + 0.0005]]), 0.03, "custom")
    be = PlanarBackend(peg, clearance=0.0)  # half a millimetre from link 4's side
    link = 4
    be.world.add_push(Push(link, (0.0, 4.0), 0.0, 2.0))
    be.command(np.full(N, POSITION), np.zeros(N), np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
    for _ in range(150):
        be.step(0.01)
    force = be.last.contact_force[link]
    assert force[1] < -1.0 and abs(force[0]) < abs(force[1])  # back along -y
    assert be.world.penetration() < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize("stiff", [dict(spring_k=100.0), dict(spring_k=100.0, servo_rate=1000.0)])
def test_two_minutes_at_the_stiffest_gains_stay_stable(stiff):
    """spring k up to 100 N m/rad and servo rates up to 1000 /s are the documented range."""
    be = PlanarBackend(random_board(11), **stiff)
    ctl = build("serpenoid")
    theta = ctl.reset()
    worst_pen, fastest = 0.0, 0.0
    for k in range(12000):  # 120 s at 100 Hz
        be.command(np.full(N, POSITION), min(1.0, k / 300) * theta, np.zeros(N),
                   np.full(N, 6.0), np.full(N, 7.0))
        be.step(0.01)
        theta = ctl.step(Observation.of_torque(np.zeros(N)), 0.01)
        if k % 10 == 0:
            worst_pen = max(worst_pen, be.world.penetration())
            fastest = max(fastest, max(abs(b.velocity) for b in be.world.bodies))
    assert np.all(np.isfinite(be.world.link_positions()))
    assert fastest < 1.0, fastest  # m/s: the joints move at most 6 rad/s
    assert worst_pen < 5e-3, worst_pen  # no link ever inside a peg by more than 5 mm


def run_over_the_bus(channel: str, seed: int, cycles: int = 600) -> tuple[np.ndarray, int]:
    be = PlanarBackend(random_board(seed))
    ctl = build("three-windows")
    with enabled_over_the_bus(channel, be) as g:
        theta = ctl.reset()
        contacts = 0
        for k in range(cycles):
            fb = g.cycle(min(1.0, k / 100) * theta)
            theta = ctl.step(Observation.of_torque(-fb.torque), 0.01)  # compliant: the run depends on the feedback
            contacts += be.last.peg_contacts
    return np.array(be.path), contacts


def test_two_lockstep_runs_with_one_seed_are_identical(channel):
    (first, touched), (second, _) = run_over_the_bus(channel, 5), run_over_the_bus(channel + "b", 5)
    assert touched > 100  # the pegs were part of the run
    assert first.shape == second.shape == (601, 2)
    assert np.array_equal(first, second)


def test_lattices_and_random_boards():
    sq = lattice(0.25, length=1.0, width=0.5)
    assert len(sq) == 5 * 3
    d = np.linalg.norm(sq.centres[:, None] - sq.centres[None], axis=2) + np.eye(len(sq))
    assert d.min() == pytest.approx(0.25)
    hexa = lattice(0.25, "hex", length=1.0, width=0.5)
    dh = np.linalg.norm(hexa.centres[:, None] - hexa.centres[None], axis=2) + np.eye(len(hexa))
    assert dh.min() == pytest.approx(0.25)
    a, b, c = random_board(3), random_board(3), random_board(4)
    assert np.array_equal(a.centres, b.centres) and not np.array_equal(a.centres, c.centres)
    gaps = np.linalg.norm(a.centres[:, None] - a.centres[None], axis=2) + np.eye(len(a))
    assert gaps.min() >= 0.68 * 0.25 and len(a) == round(2.5 * 1.5 / 0.25 ** 2)
    jit = lattice(0.25, jitter=0.2, seed=1)
    moved = np.abs(jit.centres - lattice(0.25).centres)
    assert 0 < moved.max() <= 0.2 * 0.25


def test_the_snake_starts_clear_of_pegs_at_the_edge_pointing_in():
    be = PlanarBackend(lattice(0.25))
    assert be.world.penetration() == 0.0
    assert len(be.world.pegs) < len(lattice(0.25))  # the ones under the body were taken away
    m = be.world.module_positions()
    assert 0 < m[-1, 0] < 0.1 and m[0, 0] > m[-1, 0]  # tail at the left edge, head inwards
    assert not be.world.front_half_outside()


def test_front_half_outside_the_hull_ends_a_trial():
    be = PlanarBackend(lattice(0.25, length=1.0, width=0.5))
    assert not be.world.front_half_outside()
    for body in be.world.bodies:  # carry the snake off the board, head first
        body.position = body.position + (1.2, 0.0)
    be.world.moved()
    assert be.world.front_half_outside()
    assert not PlanarBackend(free()).world.front_half_outside()  # no pegs, no hull


def test_world_specs_and_their_errors():
    assert len(parse_world("free")) == 0
    assert parse_world("pegs:7").kind == "random" and parse_world("pegs:7").seed == 7
    assert parse_world("lattice:0.3").kind == "square"
    assert parse_world("hex:0.3:0.1").kind == "hex"
    for bad in ("pegs", "pegs:x", "lattice:0.01", "moon:1", "hex:0.3:0.9"):
        with pytest.raises(ValueError, match="world"):
            parse_world(bad)


def test_pushes_are_checked():
    be = PlanarBackend(free())
    with pytest.raises(ValueError, match="link"):
        be.world.add_push(Push(10, (1.0, 0.0), 0.0, 1.0))
    with pytest.raises(ValueError, match="end after"):
        be.world.add_push(Push(2, (1.0, 0.0), 2.0, 1.0))


def test_pictures(tmp_path):
    from sim.physics.planar import render

    be = PlanarBackend(lattice(0.25, "hex"), record_every=50)
    drive(be, 6.0)
    path = np.asarray(be.path)
    png = render.snapshot(tmp_path / "snap.png", be.world.pegs, be.frame(), path)
    strip = render.strip(tmp_path / "strip.png", be.world.pegs, be.frames, panels=3)
    gif = render.animate(tmp_path / "run.gif", be.world.pegs, be.frames)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and strip.stat().st_size > 10000
    assert gif.read_bytes()[:6] == b"GIF89a" and len(be.frames) == 13


def test_sea_sim_refuses_bad_world_options(capsys):
    from tools.cli import main

    for argv, text in ((["--push", "1:0,1:0-1"], "need a --world"),
                       (["--world", "moon"], "world 'moon'"),
                       (["--world", "free", "--push", "1:0:2"], "LINK:FX,FY:START-END")):
        assert main(["sim", "--bus", "virtual:x"] + argv) == 2
        assert text in capsys.readouterr().err


def test_pressed_on_a_peg_the_springs_balance_the_peg_torque():
    """The head clamped, the rest frictionless: joint 1 bends the body into a peg beside the
    tail, and in the settled pose every spring carries the peg's moment about its joint."""
    mu = np.zeros(N)
    mu[0] = 1e4
    tail_x = PlanarBackend(free()).world.link_positions()[9, 0]
    peg = PegArray(np.array([[tail_x, 0.0254 + 0.03 + 0.01]]), 0.03, "custom")
    be = PlanarBackend(peg, ground_friction=mu, spring_damping=1.0, clearance=0.0)
    target = np.zeros(N)
    target[0] = -0.1  # swings the tail towards +y, into the peg
    be.command(np.full(N, POSITION), target, np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
    for _ in range(600):
        be.step(0.01)
    ext = be.external_torque()[0::2]
    assert be.last.peg_contacts > 0 and abs(ext[0]) > 0.2
    np.testing.assert_allclose(be.spring_torque()[0::2], -ext, rtol=0.01, atol=1e-3)
