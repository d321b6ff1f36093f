"""The held heading (controller/heading.py): the body's mean axis as the heading, the loop's
law, its latch and its period mean, the command channel's `heading`, and a daemon run whose
body is turned by a command and brought back, judged by the simulator's truth."""

from __future__ import annotations

import contextlib
import io
import json
import math

import numpy as np
import pytest

from controller.estimation import CHAINS, body_heading, virtual_chassis
from controller.estimation.rotations import euler_zyx
from controller.heading import HeadingHold, HoldGains, wrap
from controller.observation import CHASSIS, TORQUE_ONLY, Observation
from controller.registry import available, build, describe
from controller.steering import SteeredController, held
from tools.logs.reader import read_messages


def _mean_axis(rot: np.ndarray) -> float:
    return body_heading(rot[:, :, 0].mean(axis=0))


def test_the_mean_axis_stays_where_the_principal_axis_turns_round():
    """One wave along the body, its amplitude growing as pegs push it wide (to 2 rad of link
    angle): the body's first two principal axes trade places, so the chassis's x (the
    principal axis) turns by more than 60 deg; the mean axis (the body's heading) by under
    10, as the body's line has not changed."""
    chain = CHAINS["snake18-planar"]
    s = np.arange(9) / 9
    chassis, mean, x = [], [], None
    for amplitude in np.linspace(0.0, 2.0, 201):
        links = amplitude * np.sin(2 * math.pi * s + 0.3)  # each yaw joint's link angle
        q = np.zeros(chain.n)
        q[0::2] = -np.diff(np.r_[0.0, links])
        rot, centres = chain.frames(q)
        r, _ = virtual_chassis(rot, centres, x)
        x = r[:, 0]
        chassis.append(euler_zyx(r)[2])
        mean.append(_mean_axis(rot))
    turned = np.degrees(np.ptp(np.unwrap(chassis)))
    moved = np.degrees(np.ptp(np.unwrap(mean)))
    assert turned > 60.0 and moved < 10.0, (turned, moved)


def test_an_undulating_bodys_mean_axis_is_its_line_of_travel():
    """A serpenoid holding one whole wave, in every phase: its link angles are a sinusoid
    about the line of travel, so the mean axis is that line (to the angles' symmetry)."""
    chain = CHAINS["snake18-planar"]
    n = chain.n // 2
    s = np.arange(n) / n
    for phase in np.linspace(0, 2 * math.pi, 13):
        q = np.zeros(chain.n)
        q[0::2] = 0.6 * np.sin(2 * math.pi * s + phase)
        rot, centres = chain.frames(q)
        tangents = rot[:, :2, 0]
        links = np.unwrap(np.arctan2(tangents[:, 1], tangents[:, 0]))
        # the line of travel: the mean link angle's mid-range (the sinusoid's centre)
        centre = 0.5 * (links.max() + links.min())
        assert abs(math.degrees(wrap(_mean_axis(rot) - centre))) < 3.0


def test_the_law_turns_towards_the_target_and_saturates():
    g = HoldGains(lookahead=None)  # the heading alone: the line's correction is tested below
    hold = HeadingHold(1.0, target=0.0, gains=g)
    for psi, expect in [(0.1, g.gain * math.sin(0.1)), (-0.2, -g.gain * math.sin(0.2)),
                        (1.4, g.kappa_max), (-1.4, -g.kappa_max)]:
        hold.reset()
        k = hold.update(psi, 0.01)
        # psi > target: turn clockwise (kappa > 0, docs/daemon.md) back towards it
        assert k == pytest.approx(expect)
    hold.reset()
    hold.set_target(0.5)
    assert hold.update(0.5, 0.01) == 0.0
    with pytest.raises(ValueError, match="finite"):
        hold.set_target(math.nan)


def test_the_line_of_sight_steers_back_to_the_line_a_body_drifted_off():
    """Pointing 10 deg left of the line for 20 s at the nominal speed: y = v T sin(10 deg)
    to the left, and the aim is the line of sight back to it, psi* - atan(y / Delta); with
    no lookahead the aim is psi* itself. A new target starts a new line."""
    g = HoldGains()
    hold = HeadingHold(0.01, 0.0, g)
    for _ in range(2000):
        hold.update(math.radians(10), 0.01)
    y = g.speed * 20 * math.sin(math.radians(10))
    assert hold.cross == pytest.approx(y, rel=1e-6)
    assert hold.aim == pytest.approx(-math.atan(y / g.lookahead), rel=1e-6)
    hold.set_target(0.3)
    assert hold.cross == 0.0
    alone = HeadingHold(0.01, 0.0, HoldGains(lookahead=None))
    for _ in range(2000):
        alone.update(math.radians(10), 0.01)
    assert alone.cross == 0.0 and alone.aim == 0.0
    with pytest.raises(ValueError, match="lookahead"):
        HoldGains(lookahead=-1.0)


def test_the_period_mean_takes_out_the_waves_wobble():
    """psi wobbling +-20 deg at the wave's frequency about a steady 10 deg: after one period
    the loop sees 10 deg, and kappa* stays within 1 % of the steady error's."""
    period, dt = 2 * math.pi, 0.01
    hold = HeadingHold(period, 0.0, HoldGains(lookahead=None))
    ks = []
    for k in range(int(3 * period / dt)):
        t = k * dt
        ks.append(hold.update(math.radians(10 + 20 * math.sin(t)), dt))
    steady = HoldGains().gain * math.sin(math.radians(10))  # left of 0: +kappa, clockwise
    late = np.array(ks[int(period / dt) + 1:])
    assert np.abs(late - steady).max() < 0.01 * abs(steady) + 1e-9
    assert math.degrees(hold.heading) == pytest.approx(10, abs=0.1)


def test_the_latch_commits_to_one_way_round_until_the_error_is_small():
    """Pointing backwards the loop picks a side once, past latch_on, and keeps it (full
    kappa) through the wrap at 180 deg, until the error is inside latch_off."""
    g = HoldGains(lookahead=None)
    hold = HeadingHold(0.01, 0.0, g)  # a one-sample mean: the law alone
    assert hold.update(math.radians(-160), 0.01) == pytest.approx(-g.kappa_max)  # e = +160
    # carried on past the back: e is -175 deg, but the latch holds the side
    assert hold.update(math.radians(175), 0.01) == pytest.approx(-g.kappa_max)
    assert hold.update(math.radians(-100), 0.01) == pytest.approx(-g.kappa_max)  # e = 100
    assert hold.update(math.radians(-30), 0.01) == pytest.approx(-g.gain * math.sin(
        math.radians(30)))  # inside latch_off: the law again
    assert hold.latched == 0.0
    with pytest.raises(ValueError, match="latch"):
        HoldGains(latch_on=1.0, latch_off=2.0)


def test_an_unjamming_turn_goes_towards_the_target_when_the_error_is_large():
    hold = HeadingHold(0.01, 0.0, HoldGains(lookahead=None))
    hold.update(0.1, 0.01)
    assert hold.unjam_side() is None  # small error: the turns alternate as before
    hold.update(0.8, 0.01)  # pointing left of the target: turn clockwise, +kappa
    assert hold.unjam_side() == 1.0
    ctl = held(build("obstacle-aided"), 0.0)
    chassis = _chassis(heading=-0.8)
    ctl.step(Observation(np.zeros(18), chassis=chassis), 0.01)
    assert ctl.inner.unjam.prefer == -1.0


def _chassis(heading: float):
    from controller.estimation import Chassis
    return Chassis(0.0, 0.0, heading, 0.0, 0.0, 0.0, np.eye(3), 18, heading)


@pytest.mark.parametrize("name", [n for n in available() if describe(n).robot == "snake18"])
def test_every_snake_gait_holds_a_heading_and_says_it_reads_the_imu(name):
    plain = build(name)
    if not plain.omega:
        pytest.skip(f"{name} has no wave to average over")
    ctl = held(build(name), 0.0)
    assert plain.senses == TORQUE_ONLY  # the gait alone stays torque-only
    assert ctl.senses == plain.senses | {CHASSIS}
    theta = ctl.step(Observation(np.zeros(18), chassis=_chassis(0.5)), 0.01)
    assert np.isfinite(theta).all()
    kappa = ctl.steering.targets["kappa"] if isinstance(ctl, SteeredController) else \
        ctl.hold.kappa
    # left of the target: turn clockwise, which is kappa > 0 on the lateral waves and kappa < 0
    # on the caterpillar (ShapeFunction.turning)
    assert np.sign(kappa) == -ctl.hold.turning
    assert ctl.hold.turning == (1.0 if name == "caterpillar" else -1.0)


def test_a_gait_without_kappa_or_a_wave_cannot_hold_a_heading():
    with pytest.raises(ValueError, match="no wave"):
        held(build("hexapod-level"), 0.0)
    with pytest.raises(ValueError, match="no kappa"):
        SteeredController(build("hexapod-level"), hold=HeadingHold(1.0))


def test_heading_commands_are_checked_whole():
    ctl = held(build("nine-windows"), 0.0)
    with pytest.raises(ValueError, match="held heading's"):
        ctl.command({"heading": 0.2, "kappa": 0.1})
    assert ctl.hold.target == 0.0  # nothing of it taken
    assert ctl.command({"heading": 0.2, "omega": 0.8}) == {"omega": 0.8, "heading": 0.2}
    assert ctl.hold.target == 0.2 and ctl.steering.targets["omega"] == 0.8
    with pytest.raises(ValueError, match="not a number"):
        ctl.command({"heading": "north"})
    with pytest.raises(ValueError, match="holds no heading"):
        SteeredController(build("nine-windows")).command({"heading": 0.2})


def _true_heading(backend) -> float:
    return body_heading(backend.module_rotations()[:, :, 0].mean(axis=0))


def test_a_turned_body_is_brought_back_to_its_heading(tmp_path):
    """nine-windows on the bare floor holding 0 (the heading alone), commanded to 0.6 rad through the command
    channel at 10 s and back to 0 at 40 s: the simulator's truth (the modules' mean axis)
    follows, to within 0.15 rad at the end of each hold. The estimate read no truth (the
    loop only gets the bus); the truth judges it here."""
    import threading
    import time as clock

    from tools.daemon.embedded import Embedded
    from tools.daemon.session import Hooks, Session, run_session
    from tools.daemon.steer_client import SteerClient

    log, sock = tmp_path / "turned.mcap", tmp_path / "turned.sock"
    truth: list[tuple[float, float]] = []

    def watch(backend):
        truth.append((backend.time, _true_heading(backend)))
        return None

    # the heading alone (no line of sight, whose aim leaves the heading to regain a line)
    ctl = held(build("nine-windows"), 0.0, gains=HoldGains(lookahead=None))
    session = Session(ctl, sim=Embedded("free"), duration=70.0, ramp=1.0, log=str(log),
                      command_socket=str(sock), command_sync=1.0, imu_divider=1)
    summary: dict = {}
    runner = threading.Thread(target=lambda: summary.update(
        run_session(session, hooks=Hooks(until=watch))))
    runner.start()
    end = clock.time() + 60
    while not sock.exists() and clock.time() < end:
        clock.sleep(0.01)
    with SteerClient(str(sock), timeout=120) as planner:
        state = planner.step()
        while state.get("ok"):
            t = state["t"]
            command = {"heading": 0.6} if 10 <= t < 11 else {"heading": 0.0} if 40 <= t < 41 \
                else {}
            state = planner.step(**command)
    runner.join(120)
    assert summary["exit"] == 0
    t = np.array([a for a, _ in truth]) - 1.0 - 0.01  # the world's clock to the run's
    psi = np.unwrap([b for _, b in truth])
    psi -= psi[0]

    def at(when: float) -> float:  # the true heading over the wave period before `when`
        span = (t > when - 2 * math.pi) & (t <= when)
        return float(psi[span].mean())

    assert abs(at(39.0) - 0.6) < 0.15, at(39.0)
    assert abs(at(69.0)) < 0.15, at(69.0)
    est = [m["heading"] for _, _, m in read_messages(log, {"/chassis"})]
    assert max(est) > 0.45  # the estimate saw the turn that the truth saw
