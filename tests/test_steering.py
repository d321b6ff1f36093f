"""Steering a running gait (issue 18): the steered shape against the unsteered one, the
command checks, and a daemon driven through its Unix socket as a planner would drive it."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from controller.registry import build
from controller.steering import SteeredController, SteeredShape
from controller.observation import Observation
from tools.cli import main
from tools.logs.reader import read_messages
from tools.daemon.steer_client import SteerClient, SteerRefused

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", ["serpenoid", "three-windows", "nine-windows",
                                  "single-amplitude", "hexapod-level"])
def test_a_steered_gait_left_alone_is_the_gait_bit_for_bit(name):
    plain, steered = build(name), SteeredController(build(name))
    rng = np.random.default_rng(3)
    a, b = [plain.reset()], [steered.reset()]
    for _ in range(400):
        tau = rng.normal(0, 0.3, plain.n_joints)
        a.append(plain.step(Observation.of_torque(tau), 0.01))
        b.append(steered.step(Observation.of_torque(tau), 0.01))
    assert np.array_equal(np.array(a), np.array(b))


def test_omega_runs_the_wave_on_a_gait_clock():
    """On the serpenoid (eq. 11), theta = kappa + A sin(eta s - omega t): at twice the speed
    the phase advances twice as fast, and the offset kappa adds to every in-plane joint."""
    st = SteeredController(build("serpenoid"))
    for name in ("omega", "kappa"):  # no slew: the targets at once
        st.steering.limits[name] = type(st.steering.limits[name])(-3, 3, 1e6)
    st.reset()
    st.command({"omega": 2.0, "kappa": 0.1})
    for _ in range(100):
        theta = st.step(Observation.of_torque(np.zeros(18)), 0.01)
    assert st.steering.tau(st.t) == pytest.approx(100 * 0.01 * 2.0)  # from the next step on
    inner = build("serpenoid")
    inner.reset()
    expected = inner.shape.theta(inner.shape.nominal(0.0)[0], st.steering.tau(st.t))
    in_plane = np.arange(0, 18, 2)
    expected[in_plane] += 0.1
    np.testing.assert_allclose(theta, expected, atol=1e-12)
    assert np.all(theta[1::2] == 0)  # the out-of-plane joints stay straight


@pytest.mark.parametrize("name", ["caterpillar", "sidewinding", "torsional-windows"])
def test_kappa_on_a_3d_gait_bends_only_its_in_plane_joints(name):
    """The heading turns in the floor's plane: on the gaits that drive all 18 joints, kappa
    goes to the in-plane ones and the out-of-plane joints keep the gait's own angles."""
    st, plain = SteeredController(build(name)), build(name)
    st.steering.limits["kappa"] = type(st.steering.limits["kappa"])(-0.4, 0.4, 1e6)
    st.reset()
    plain.reset()
    st.command({"kappa": 0.2})
    zero = np.zeros(18)
    for _ in range(3):  # the command lands on the next step
        theta, reference = st.step(Observation.of_torque(zero), 0.01), plain.step(Observation.of_torque(zero), 0.01)
    np.testing.assert_allclose(theta[0::2] - reference[0::2], 0.2, atol=1e-12)
    np.testing.assert_allclose(theta[1::2], reference[1::2], atol=1e-12)


def test_a_gait_faster_than_the_default_omega_range_can_still_be_slowed():
    """The caterpillar runs at omega -4.8, outside the default steering range [-3, 3]: the
    range widens to its own omega, so a planner can slow it without a TOML table."""
    st = SteeredController(build("caterpillar"))
    assert st.steering.limits["omega"].low == -4.8
    assert st.command({"omega": -4.0}) == {"omega": -4.0}
    with pytest.raises(ValueError):
        st.command({"omega": -6.0})
    assert SteeredController(build("serpenoid")).steering.limits["omega"].high == 3.0


def test_a_command_is_taken_whole_or_refused_whole():
    st = SteeredController(build("three-windows"))
    before = dict(st.steering.targets)
    for bad in ({"kappa": 0.2, "omega": 99}, {"kappa": 0.2, "wings": 1}, {"kappa": "left"},
                {"kappa": float("nan")}, {}, ["kappa"]):
        with pytest.raises(ValueError):
            st.command(bad)
        assert st.steering.targets == before
    assert "eta" not in st.steering.values  # travelling windows: eta cannot change running
    with pytest.raises(ValueError, match="no steerable 'eta'"):
        st.command({"eta": 2.0})
    assert st.command({"kappa": 0.2, "omega": -1.0}) == {"kappa": 0.2, "omega": -1.0}


def test_slewing_keeps_every_setpoint_step_within_the_loops_limit():
    st = SteeredController(build("three-windows"))
    theta = [st.reset()]
    for k in range(1500):
        if k == 100:
            st.command({"kappa": 0.4, "omega": -3.0, "amplitude": 1.5})
        if k == 900:
            st.command({"kappa": -0.4, "omega": 3.0, "amplitude": 0.0})
        theta.append(st.step(Observation.of_torque(np.zeros(18)), 0.01))
    step = np.abs(np.diff(theta, axis=0)).max()
    assert step < 6.0 * 0.01  # the modules' speed_limit (6 rad/s) over one 100 Hz cycle
    # without slewing, the same commands jump: the limit is the slew, not luck
    st2 = SteeredController(build("three-windows"))
    theta2 = [st2.reset()]
    for name in st2.steering.limits:
        st2.steering.limits[name] = type(st2.steering.limits[name])(
            st2.steering.limits[name].low, st2.steering.limits[name].high, 1e6)
    st2.command({"kappa": 0.4, "omega": -3.0, "amplitude": 1.5})
    theta2.append(st2.step(Observation.of_torque(np.zeros(18)), 0.01))
    assert np.abs(np.diff(theta2, axis=0)).max() > 0.3


# ---------------------------------------------------------------------- through the socket
def _steered_run(tmp_path, name: str, commands: list[dict], world: str = "pegs:7",
                 duration: float = 20.0, controller: str = "nine-windows"
                 ) -> tuple[dict, Path, list]:
    """A lockstep daemon run with a command socket; `commands` sent as soon as it listens.
    Returns the summary, the log and the replies."""
    from tools.daemon.session import Session, run_session
    sock, log = tmp_path / f"{name}.sock", tmp_path / f"{name}.mcap"
    s = Session(build(controller), sim=world, duration=duration, log=str(log),
                command_socket=str(sock))
    out = {}
    thread = threading.Thread(target=lambda: out.update(run_session(s)))
    thread.start()
    replies = []
    try:
        end = time.time() + 30
        while not sock.exists() and time.time() < end:
            time.sleep(0.01)
        assert stat.S_IMODE(os.stat(sock).st_mode) == 0o600  # this user only
        with SteerClient(str(sock)) as client:
            for c in commands:
                try:
                    replies.append(client.set(**c))
                except SteerRefused as exc:
                    replies.append(str(exc))
    finally:
        thread.join(120)
    assert out["exit"] == 0, out["reason"]
    assert not sock.exists()  # removed at the end
    return out, log, replies


def _heading(log: Path) -> float:
    """The direction of the centre of mass's net displacement over the control (rad, from +x,
    counter-clockwise positive): the straight gait travels along +x, head first."""
    d = _displacement(log)
    return float(np.arctan2(d[1], d[0]))


def _displacement(log: Path) -> np.ndarray:
    com = np.array([m["com"] for _, _, m in read_messages(log, {"/world"})
                    if m.get("phase") == "run"])
    return com[-1] - com[0]


def _turning_of_a_bent_body(kappa: float) -> float:
    """Which way a body bent by kappa on every in-plane joint curves, traversed head first
    (the way it travels): the planar world posed at those angles, its modules' turning."""
    from sim.physics.planar import PegArray
    from sim.physics.planar.world import PlanarWorld
    world = PlanarWorld(PegArray(np.zeros((0, 2)), 0.01, "none"))
    world.pose(np.full(9, kappa))
    m = world.module_positions()[::-1]  # tail to head: the way the body moves along itself
    d = np.diff(m, axis=0)
    return float(np.sum(d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]))


@pytest.mark.slow
def test_kappa_turns_the_heading_its_way_and_omega_below_zero_reverses(tmp_path):
    straight, log0, _ = _steered_run(tmp_path, "straight", [])
    left, log_p, r1 = _steered_run(tmp_path, "plus", [{"kappa": 0.3}])
    right, log_m, _ = _steered_run(tmp_path, "minus", [{"kappa": -0.3}])
    back, log_b, _ = _steered_run(tmp_path, "back", [{"omega": -1.0}])
    assert r1[0]["targets"] == {"kappa": 0.3}
    assert straight["progress_m"] > 0.2  # the straight gait gets through this board
    turns = {k: _heading(log) for k, log in (("0", log0), ("+", log_p), ("-", log_m))}
    assert abs(turns["0"]) < 0.2  # straight on
    expected = np.sign(_turning_of_a_bent_body(0.3))  # kappa > 0 bends it clockwise
    assert np.sign(turns["+"] - turns["0"]) == expected
    assert np.sign(turns["-"] - turns["0"]) == -expected
    assert abs(turns["+"] - turns["0"]) > 0.5 and abs(turns["-"] - turns["0"]) > 0.5
    # the wave runs tail to head: the snake goes the other way along its body
    d0, db = _displacement(log0), _displacement(log_b)
    assert d0 @ db < 0 and np.linalg.norm(db) > 0.05
    for log in (log_p, log_m, log_b):  # continuous: the controller never asked for a jump
        assert sum(m["limited"] for _, _, m in read_messages(log, {"/loop"})) == 0
        commands = [m for _, _, m in read_messages(log, {"/command"})]
        assert len(commands) == 1 and commands[0]["accepted"]


def test_a_refused_command_changes_nothing_and_is_logged(tmp_path):
    plain, log0, _ = _steered_run(tmp_path, "plain", [], duration=3.0)
    refused, log_r, replies = _steered_run(tmp_path, "refused",
                                           [{"kappa": 0.1, "omega": 50.0}, {"wings": 1.0}],
                                           duration=3.0)
    assert "outside" in replies[0] and "no steerable 'wings'" in replies[1]
    a = [m["setpoint"] for _, _, m in read_messages(log0, {"/joints"})]
    b = [m["setpoint"] for _, _, m in read_messages(log_r, {"/joints"})]
    assert a == b
    commands = [m for _, _, m in read_messages(log_r, {"/command"})]
    assert [c["accepted"] for c in commands] == [False, False]


def test_a_client_that_connects_as_soon_as_the_socket_appears_is_never_refused(tmp_path):
    """The socket's path appears only once it listens (a CI run caught a client refused in
    the moment between bind and listen), and goes before the socket closes."""
    from tools.daemon.commands import CommandServer
    for k in range(40):
        path = tmp_path / f"s{k}.sock"
        made: list = []
        starter = threading.Thread(target=lambda: made.append(
            CommandServer(path, SteeredController(build("serpenoid")))))
        starter.start()
        deadline = time.time() + 10
        while not path.exists():  # as a planner polling for it would, without sleeping
            assert time.time() < deadline, "the command server never made its socket"
        with SteerClient(str(path)):
            pass
        starter.join()
        made[0].close()
        assert not path.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".sea-")]  # no staging left


def test_a_second_daemon_on_the_same_socket_is_refused(tmp_path):
    sock = tmp_path / "busy.sock"
    first = subprocess.Popen([sys.executable, "-m", "tools.cli", "control", "--sim", "free",
                              "--realtime", "--duration", "20", "--command-socket", str(sock),
                              "--max-overrun-fraction", "1"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        end = time.time() + 30
        while not sock.exists() and time.time() < end:
            time.sleep(0.05)
        second = subprocess.run([sys.executable, "-m", "tools.cli", "control", "--sim", "free",
                                 "--duration", "1", "--command-socket", str(sock)], cwd=ROOT,
                                capture_output=True, text=True, timeout=60)
        assert second.returncode == 3
        assert f"another daemon serves commands on {sock}" in second.stderr
        with SteerClient(str(sock)) as client:  # the first one still answers
            assert client.get()["ok"]
    finally:
        first.terminate()
        first.communicate(timeout=30)
    assert not sock.exists()


def test_a_foxglove_panel_steers_through_the_live_view(tmp_path):
    """A client publishing JSON on /steer (what Foxglove's Publish panel sends) reaches the
    daemon's command socket: the command shows on /command, taken."""
    from foxglove_client import LiveClient
    import re
    sock, log = tmp_path / "live.sock", tmp_path / "live.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "control", "--sim", "free",
                             "--realtime", "--duration", "4", "--live", "0",
                             "--command-socket", str(sock), "--log", str(log),
                             "--max-overrun-fraction", "1"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        while url is None:
            line = proc.stderr.readline()
            assert line, proc.communicate()
            found = re.search(r"ws://[\d.]+:\d+", line)
            url = found.group(0) if found else None
        client = LiveClient(url)
        client.wait_for_topics({"/command"})
        assert "clientPublish" in client.server_info["capabilities"]
        client.publish("/steer", {"kappa": 0.2})
        client.publish("/steer", {"kappa": 5.0}, channel_id=2)
        time.sleep(1.0)
        client.close()
    finally:
        out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, out + err
    commands = [m for _, _, m in read_messages(log, {"/command"})]
    assert [(c["params"], c["accepted"]) for c in commands] == [
        ({"kappa": 0.2}, True), ({"kappa": 5.0}, False)]


def test_a_planner_steps_a_synchronised_run_tick_by_tick(tmp_path, capsys):
    """--command-sync: the run waits at each tick for the planner's step, whose targets are
    taken there; every reply is the next tick's state, with the pose."""
    from tools.daemon.session import Session, run_session
    sock = tmp_path / "sync.sock"
    s = Session(build("nine-windows"), sim="pegs:7", duration=3.0, ramp=0.5,
                log=str(tmp_path / "sync.mcap"), command_socket=str(sock), command_sync=0.5)
    out = {}
    runner = threading.Thread(target=lambda: out.update(run_session(s)))
    runner.start()
    ticks = []
    try:
        while not sock.exists():
            time.sleep(0.01)
        with SteerClient(str(sock)) as planner:
            state = planner.step()
            while state.get("ok"):
                ticks.append((state["t"], len(state["pose"]["modules"])))
                if len(ticks) == 2:  # `sea steer --get` while the run waits: the limits too
                    assert main(["steer", "--socket", str(sock), "--get"]) == 0
                    got = capsys.readouterr().out
                    kappa = SteeredShape(build("nine-windows").shape).limits["kappa"]
                    assert f"{kappa.low:g} to {kappa.high:g}, {kappa.rate:g} /s" in got
                    assert "target" in got and "omega" in got
                state = planner.step(kappa=0.1 * len(ticks) % 0.3)
            assert state.get("done")
    finally:
        runner.join(60)
    assert out["exit"] == 0
    # `sea log info`: the commands summed up (count, range); each one with --events
    assert main(["log", "info", str(tmp_path / "sync.mcap")]) == 0
    info = capsys.readouterr().out
    assert "commands: 7 from 0.50 to 3.50 s, 7 taken, 0 refused; kappa " in info
    assert "command taken" not in info
    assert main(["log", "info", str(tmp_path / "sync.mcap"), "--events"]) == 0
    assert capsys.readouterr().out.count("command taken") == 7
    assert [round(t, 2) for t, _ in ticks] == [0.5 * k for k in range(1, 8)]  # 0.5 to 3.5 s
    assert all(n == 18 for _, n in ticks)
    taken = [(round(t, 2), m["params"]) for _, t, m in read_messages(tmp_path / "sync.mcap",
                                                                      {"/command"})]
    assert [t for t, _ in taken] == [0.5 * k for k in range(1, 8)]  # each at its own tick


def test_a_socket_path_longer_than_sun_path_still_serves_and_refuses_a_second(tmp_path):
    """A CI run's pytest folder put the goal experiment's socket at 108 bytes, one past what a
    Unix socket address holds: the server bound it (through its short staging name), the
    client could not connect. Both sides reach such a path now, and a live server on it is
    found busy, not unlinked as if it were stale."""
    from tools.daemon.commands import CommandServer, CommandSocketBusy
    deep = tmp_path / ("d" * 60) / ("e" * 30)
    deep.mkdir(parents=True)
    path = deep / "steered-obstacle-aided-seed1100.sock"
    assert len(str(path)) > 107
    server = CommandServer(path, SteeredController(build("serpenoid")))
    try:
        with SteerClient(str(path)) as client:
            assert client.get()["ok"]
        with pytest.raises(CommandSocketBusy):
            CommandServer(path, SteeredController(build("serpenoid")))
        assert path.exists()
    finally:
        server.close()
    assert not path.exists()


def test_a_synchronised_run_whose_planner_is_silent_goes_on_without_it(tmp_path, monkeypatch):
    """--command-sync with no planner stepping: after SYNC_WAIT the run goes on unsynchronised
    (it used to divide by the sync period it had just dropped), and says so on /command."""
    from tools.daemon import commands
    from tools.daemon.session import Session, run_session
    monkeypatch.setattr(commands, "SYNC_WAIT", 0.3)
    s = Session(build("serpenoid"), sim="free", duration=1.5, ramp=0.2,
                log=str(tmp_path / "silent.mcap"), command_socket=str(tmp_path / "s.sock"),
                command_sync=0.5)
    assert run_session(s)["exit"] == 0
    records = [m for _, _, m in read_messages(tmp_path / "silent.mcap", {"/command"})]
    assert len(records) == 1 and not records[0]["accepted"]
    assert "no planner stepped the run" in records[0]["reason"]


def test_the_planners_heading_and_pursuit_signs():
    from tools.experiments.goal import heading, pursue
    body = np.column_stack([np.linspace(0.0, -1.0, 18), np.zeros(18)])  # head at +x
    assert heading(body) == pytest.approx(0.0)
    assert abs(heading(body[::-1])) == pytest.approx(np.pi)  # the same axis, head the other end
    # a goal to the left (counter-clockwise) asks for kappa < 0, which turns the snake that way
    kappa, alpha = pursue((0.0, 0.0), heading(body), (1.0, 1.0))
    assert alpha == pytest.approx(np.pi / 4) and kappa < 0
    assert pursue((0.0, 0.0), heading(body), (1.0, -1.0))[0] > 0


def test_an_adaptive_nominal_follows_sigma_d_within_its_bounds():
    from controller.steering import Adapt
    quiet = SteeredController(build("nine-windows"), adapt=Adapt(5.0, 0.6, 1.4))
    quiet.reset()
    for _ in range(500):  # no torque: sigma_d stays on sigma_0, so A0 stays where it was
        quiet.step(Observation.of_torque(np.zeros(18)), 0.01)
    assert quiet.steering.values["amplitude"] == pytest.approx(1.0, abs=1e-9)
    pressed = SteeredController(build("nine-windows"), adapt=Adapt(5.0, 0.6, 1.4))
    pressed.reset()
    history = []
    for _ in range(3000):  # a steady push against the bending: sigma_d's amplitudes fall
        theta = pressed.shape.inner.theta(pressed.sigma_d, pressed.t)
        pressed.step(Observation.of_torque(-2.0 * np.sign(theta)), 0.01)
        history.append((pressed.steering.values["amplitude"],
                        float(np.abs(pressed.sigma_d[pressed.steering._amp_mask]).mean())))
    a0, mean_sigma = np.array(history).T
    assert a0[-1] < 0.95 and a0.min() >= 0.6 - 1e-12  # it followed, and stayed in bounds
    assert np.all(np.diff(a0[:200]) <= 1e-12)  # slowly, towards sigma_d (which is below)
    assert mean_sigma[100] < a0[100]


def test_the_goal_and_adapt_experiments_run_short(tmp_path, capsys):
    """CI's short variant of `sea experiment goal` and `adapt` (docs/experiments.md has the
    full runs): every condition runs and reports."""
    import json as _json
    from tools.cli import main
    assert main(["experiment", "goal", "--trials", "1", "--time", "4", "--out", str(tmp_path),
                 "--no-progress", "--json"]) == 0
    goal = _json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(goal["table"]) == {"open-loop-heading", "steered-open-loop",
                                  "steered-nine-windows", "steered-obstacle-aided"}
    steered = [r for r in goal["trials"] if r["condition"] != "open-loop-heading"]
    assert all(r["path_length_m"] > 0 for r in goal["trials"])
    logs = [Path(r["log"]) for r in steered]
    assert all(any(True for _ in read_messages(p, {"/command"})) for p in logs)
    assert main(["experiment", "adapt", "--trials", "1", "--time", "5", "--out", str(tmp_path),
                 "--no-progress", "--json"]) == 0
    adapt = _json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(adapt["comparisons"]) == 2 and len(adapt["trials"]) == 4


def test_the_hexapods_height_and_roll_are_steered_set_points():
    st = SteeredController(build("hexapod-level"))
    st.reset()
    assert set(st.steering.values) == {"height", "roll"}
    st.command({"height": 0.7, "roll": -0.1})
    sigma0 = []
    for _ in range(200):
        st.step(Observation.of_torque(np.zeros(12)), 0.01)
        sigma0.append(st.sigma_0)
    sigma0 = np.array(sigma0)
    rate = st.steering.limits["height"].rate
    assert np.abs(np.diff(sigma0[:, 0])).max() <= rate * 0.01 + 1e-12  # slewed
    np.testing.assert_allclose(sigma0[-1], [0.7, -0.1])


def test_a_toml_steering_table_sets_the_limits(tmp_path):
    from tools.cli.control import load_controller
    path = tmp_path / "steer.toml"
    path.write_text('controller = "nine-windows"\n[steering]\nkappa = {low = -0.1, high = 0.2, '
                    'rate = 0.05}\n')
    ctl, registers, limits = load_controller(str(path), "snake18")
    st = SteeredController(ctl, limits)
    assert vars(st.steering.limits["kappa"]) == {"low": -0.1, "high": 0.2, "rate": 0.05}
    with pytest.raises(ValueError, match=r"outside \[-0.1, 0.2\]"):
        st.command({"kappa": 0.3})
    bad = tmp_path / "bad.toml"
    bad.write_text('controller = "nine-windows"\n[steering]\nwings = {rate = 1}\n')
    with pytest.raises(ValueError, match="not a steerable parameter"):
        load_controller(str(bad), "snake18")


def test_a_command_leaves_the_compliant_state_as_it_was():
    st = SteeredController(build("nine-windows"))
    st.reset()
    rng = np.random.default_rng(5)
    for _ in range(300):
        st.step(Observation.of_torque(rng.normal(0, 0.5, 18)), 0.01)
    e, v = st.dynamics.e.copy(), st.dynamics.v.copy()
    st.command({"kappa": 0.3, "omega": -1.0, "amplitude": 0.8})
    assert np.array_equal(st.dynamics.e, e) and np.array_equal(st.dynamics.v, v)
