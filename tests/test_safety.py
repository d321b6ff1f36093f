"""Host behaviour of docs/safety.md that is not a fault injection: setpoint limits on both
sides, e-stop across a host restart, configuration only while DISABLED, `sea bus set-id` and
the loopback-only hub."""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from controller.interface import Declared
from controller.registry import build
from sea_modules.bus import open_bus
from sea_modules import ModuleGroup
from sea_modules.protocol import State, Status
from sim.bus.inprocess import pair
from sim.bus.server import SimulatedModules
from tools.cli import main
from tools.daemon.embedded import Embedded
from tools.daemon.session import Session, run_session
from tools.logs.reader import read_messages


class Wild(Declared):
    """A controller gone wrong: a +-3 rad square wave on every joint, switching every 0.5 s,
    then (with `nan_at`) not a number."""

    name, robot, n_joints, names = "wild", "snake18", 18, ("a",)

    def __init__(self, nan_at: float = math.inf):
        self.nan_at, self.t = nan_at, 0.0
        self.sigma_0 = self.sigma_d = self.force = self.projected = np.zeros(1)

    def _out(self) -> np.ndarray:
        if self.t >= self.nan_at:
            return np.full(18, np.nan)
        return np.full(18, 3.0 if int(self.t / 0.5) % 2 == 0 else -3.0)

    def reset(self, t0: float = 0.0) -> np.ndarray:
        self.t = t0
        return self._out()

    def step(self, tau_ext, dt: float) -> np.ndarray:
        self.t += dt
        return self._out()


def _embedded():
    return pair(lambda end: SimulatedModules(end, "snake18", mode="lockstep"))


def test_the_host_clamps_setpoints_to_the_module_limits_and_their_speed(tmp_path):
    log = tmp_path / "wild.mcap"
    summary = run_session(Session(Wild(), sim="ideal", duration=2, ramp=0.2, log=str(log),
                                  can_log=False))
    assert summary["exit"] == 0
    rows = [m for t, _, m in read_messages(log, {"/joints"}) if t == "/joints"]
    sp = np.array([m["setpoint"] for m in rows])
    assert np.abs(sp).max() <= math.pi / 2 + 1e-9  # position_min/max of the modules
    assert np.abs(np.diff(sp, axis=0)).max() <= 6.0 / 100 + 1e-9  # speed_limit x dt
    assert np.abs(sp).max() > 1.5  # it did get there: the clamp is not a freeze
    assert summary["loop"]["limited"] > 1000
    events = [m for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    assert [e["kind"] for e in events].count("limited") == 1  # said once, counted always


def test_the_module_clamps_what_a_host_sends_beyond_its_limits():
    host, sim = _embedded()
    with ModuleGroup(host, range(1, 19)) as group:
        group.discover(strict=True)
        group.configure({"position_max": 0.4})
        group.enable()
        for _ in range(200):
            fb = group.cycle(np.full(18, 3.0))  # no host limit here: the raw driver
        assert fb.has(Status.LIMIT).all()
        assert fb.position.max() < 0.41
    host.shutdown()


def test_a_controller_output_that_is_not_finite_is_a_safe_stop(tmp_path):
    log = tmp_path / "nan.mcap"
    summary = run_session(Session(Wild(nan_at=1.0), sim="ideal", duration=3, ramp=0.2,
                                  log=str(log), can_log=False))
    assert summary["exit"] == 1 and summary["reason"].startswith("controller output not finite")
    assert [m["kind"] for t, _, m in read_messages(log, {"/events"}) if t == "/events"][-1] == "controller"


def test_an_e_stop_survives_a_host_restart_until_an_operator_clears_it(tmp_path):
    modules = _embedded()
    host, sim = modules
    first = run_session(Session(build("serpenoid"), sim=Embedded("ideal", running=modules),
                                duration=1, ramp=0.2))
    assert first["exit"] == 0
    with ModuleGroup(host, range(1, 19)) as operator:  # sea bus estop
        operator.estop(wait=True)
        operator.reset(wait=False)  # a reset does not release it either
        time.sleep(0.05)
    assert (sim.firmware.state == int(State.ESTOP)).all()
    restarted = run_session(Session(build("serpenoid"), sim=Embedded("ideal", running=modules),
                                    duration=1, ramp=0.2))
    assert restarted["exit"] == 1 and "ESTOP" in restarted["reason"]
    assert "sea bus clear" in restarted["reason"]
    assert (sim.firmware.state == int(State.ESTOP)).all()  # untouched by the new host
    with ModuleGroup(host, range(1, 19)) as operator:  # sea bus clear
        operator.clear()
    again = run_session(Session(build("serpenoid"), sim=Embedded("ideal", running=modules),
                                duration=1, ramp=0.2))
    assert again["exit"] == 0
    host.shutdown()


def _sea(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_configuration_writes_are_refused_unless_disabled(capsys):
    with open_bus("virtual:cfg") as modules_bus, SimulatedModules(modules_bus, "snake18"):
        with ModuleGroup("virtual:cfg", range(1, 19)) as group:
            group.discover(strict=True)
            group.enable(nodes=[3])
            code, _, err = _sea(capsys, "bus", "config", "set", "--bus", "virtual:cfg",
                                "--node", "3", "watchdog_ms", "200")
            assert code == 1 and "WRONG_STATE" in err and "module 3" in err
            assert group.read(3, "watchdog_ms") == 50  # unchanged
            group.disable(nodes=[3])
            code, out, _ = _sea(capsys, "bus", "config", "set", "--bus", "virtual:cfg",
                                "--node", "3", "watchdog_ms", "200")
            assert code == 0 and "node 3: watchdog_ms = 200" in out


def test_set_id_renumbers_by_serial_only_while_disabled_and_keeps_it_over_a_reset(capsys):
    bus = "virtual:ids"
    with open_bus(bus) as modules_bus, SimulatedModules(modules_bus, "snake18"):
        with ModuleGroup(bus, [3, 20]) as group:
            serial = int(group.read(3, "serial_number"))
            group.enable(nodes=[3])
            code, _, err = _sea(capsys, "bus", "set-id", "--bus", bus, "--serial", hex(serial),
                                "--node", "20")
            assert code == 1 and "WRONG_STATE" in err
            group.disable(nodes=[3])
            code, _, err = _sea(capsys, "bus", "set-id", "--bus", bus, "--serial", hex(serial),
                                "--node", "4")
            assert code == 1 and "node 4 is taken" in err
            code, out, _ = _sea(capsys, "bus", "set-id", "--bus", bus, "--serial", hex(serial),
                                "--node", "20", "--json")
            assert code == 0 and json.loads(out) == {"serial": serial, "node": 20,
                                                     "previous": 3}
            group.reset(nodes=[20])  # a reboot keeps the stored id
            assert group.read(20, "serial_number") == serial
            assert group.states[20] == State.DISABLED
        code, out, _ = _sea(capsys, "bus", "scan", "--bus", bus, "--json")
        nodes = {row["node"] for row in json.loads(out)}
        assert 3 not in nodes and 20 in nodes and len(nodes) == 18
        code, _, err = _sea(capsys, "bus", "set-id", "--bus", bus, "--serial", "0x1234",
                            "--node", "30")
        assert code == 1 and "no module with serial 0x1234" in err


def _listening(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp{,6} writes them) listening on `port`."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        path = Path(table)
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            address, hexport = local.rsplit(":", 1)
            if int(hexport, 16) == port and state == "0A":  # LISTEN
                found.append(address)
    return found


def test_the_hub_listens_on_loopback_only_unless_asked():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "bus", "hub", "--port",
                             str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        deadline = time.monotonic() + 15
        while not _listening(port) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        assert _listening(port) == ["0100007F"]  # 127.0.0.1, and nothing else
        with open_bus(f"remote:ws://127.0.0.1:{port}") as modules_bus, \
                SimulatedModules(modules_bus, "snake18"):
            with ModuleGroup(f"remote:ws://127.0.0.1:{port}", range(1, 19)) as group:
                assert group.discover(timeout=3.0).ok
    finally:
        proc.terminate()
        proc.wait(10)
    assert proc.returncode == 0
    assert "ws://127.0.0.1:" in proc.stdout.read()


def test_sea_sim_serves_cannelloni_on_the_address_given_only():
    """The recipes' `cannelloni-server:127.0.0.1:...` listens on loopback and nowhere else."""
    proc = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--bus",
                             "cannelloni-server:127.0.0.1:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        ready = proc.stdout.readline()
        port = int(ready.split("cannelloni-server:127.0.0.1:")[1].split(" ")[0])
        assert _listening(port) == ["0100007F"], ready  # 127.0.0.1, and nothing else
    finally:
        proc.terminate()
        proc.wait(10)
    assert proc.returncode == 0, proc.stderr.read()


def test_no_source_file_binds_every_interface_by_default():
    """The audit of docs/safety.md, kept true: no code of ours names the any-address."""
    root = Path(__file__).resolve().parents[1]
    offenders = [str(p.relative_to(root)) for d in ("sea_modules", "sim", "controller", "tools",
                                                   "bench")
                 for p in (root / d).rglob("*.py") if "0.0.0.0" in p.read_text()]
    assert offenders == []


def test_a_restarted_daemon_keeps_the_last_runs_log_and_takes_faults_from_the_command_line(
        tmp_path, capsys):
    name = str(tmp_path / "run-{time}.mcap")
    args = ["control", "--sim", "ideal", "--controller", "serpenoid", "--duration", "2",
            "--ramp", "0.2", "--log", name, "--json"]
    assert main(args + ["--fault", "silent:5@0.5"]) == 1
    first = json.loads(capsys.readouterr().out)
    assert first["reason"] == "lost module(s) [5]" and first["faults"]["silent"] > 0
    time.sleep(1.1)  # the name has a resolution of a second
    assert main(args) == 0
    logs = sorted(tmp_path.glob("run-*Z.mcap"))
    assert len(logs) == 2 and str(logs[0]) == first["log"]
    assert main(["control", "--bus", "virtual:x", "--fault", "drop:1:0.1"]) == 2
    assert "--fault is for the embedded simulator" in capsys.readouterr().err


def test_sea_bus_estop_latches_every_module_and_clear_without_nodes_releases_them(capsys):
    with open_bus("virtual:es") as modules_bus, SimulatedModules(modules_bus, "snake18") as sim:
        code, out, _ = _sea(capsys, "bus", "estop", "--bus", "virtual:es")
        assert code == 0 and "latched on 18 of 18" in out
        assert (sim.firmware.state == int(State.ESTOP)).all()
        code, out, _ = _sea(capsys, "bus", "clear", "--bus", "virtual:es", "--json")
        assert code == 0 and json.loads(out) == {"cleared": list(range(1, 19))}
        assert (sim.firmware.state == int(State.DISABLED)).all()
