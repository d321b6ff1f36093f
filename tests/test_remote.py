"""Across processes: a python-can-remote hub on 127.0.0.1, `sea sim` in a subprocess, and
ModuleGroup (and `sea bus`) driving the modules through the hub."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from sea_modules import ModuleGroup, State, Status

from across import free_port, realtime_across, wait_for_port


@pytest.fixture
def hub():
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "can_remote", "-H", "127.0.0.1", "-p", str(port),
         "-i", "virtual", "-c", f"hub-{port}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_port(port, proc)
        yield f"remote:ws://127.0.0.1:{port}"
    finally:
        proc.terminate()
        proc.wait(10)


def sea(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True,
                          text=True, timeout=60, **kw)


def test_sea_sim_in_a_subprocess_driven_through_the_hub(hub):
    sim = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--bus", hub,
                            "--robot", "snake18", "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready = sim.stdout.readline()
        assert "serving 18 modules" in ready, ready + sim.stderr.read()
        scan = sea("bus", "scan", "--bus", hub, "--json")
        assert scan.returncode == 0, scan.stderr
        rows = json.loads(scan.stdout)
        assert [r["node"] for r in rows] == list(range(1, 19))
        assert {r["state"] for r in rows} == {"DISABLED"} and rows[0]["serial"] == 0x5EA00001

        with ModuleGroup(hub, range(1, 19), feedback_timeout=0.5) as group:
            assert group.discover(1.0).ok
            group.configure({"watchdog_ms": 200})
            group.enable()
            target = 0.3 * np.sin(np.linspace(0, np.pi, 18))
            for c in range(60):
                fb = group.cycle(target * min(1.0, c / 20))
            assert fb.all_fresh and np.all(fb.has(Status.ENABLED))
            assert fb.position == pytest.approx(target, abs=0.01)
            assert np.all(np.abs(fb.torque - 20.0 * fb.deflection) <= 1e-3)
            group.disable()
            assert set(group.states.values()) == {State.DISABLED}
            assert group.counters().missing_feedback.sum() == 0

        got = sea("bus", "config", "get", "--bus", hub, "--node", "4", "watchdog_ms")
        assert got.returncode == 0 and "watchdog_ms = 200" in got.stdout, got.stderr
        refused = sea("bus", "config", "set", "--bus", hub, "--node", "4", "watchdog_ms", "1")
        assert refused.returncode == 2 and "watchdog_ms" in refused.stderr
    finally:
        sim.send_signal(signal.SIGTERM)
        out, err = sim.communicate(timeout=15)
    assert sim.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["syncs"] >= 60 and summary["frames_sent"] > 60 * 18
    assert summary["simulated_time"] == pytest.approx(summary["syncs"] / 100.0)


def test_bus_estop_and_clear_from_the_command_line(hub):
    sim = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--bus", hub,
                            "--robot", "hexapod12", "--mode", "realtime"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env={**os.environ})
    try:
        assert "serving 12 modules" in sim.stdout.readline()
        stop = sea("bus", "estop", "--bus", hub, "--json")
        assert stop.returncode == 0, stop.stderr
        assert json.loads(stop.stdout)["latched"] == list(range(1, 13))
        nodes = [a for n in range(1, 13) for a in ("--node", str(n))]
        cleared = sea("bus", "clear", "--bus", hub, *nodes)
        assert cleared.returncode == 0, cleared.stderr
        scan = json.loads(sea("bus", "scan", "--bus", hub, "--json").stdout)
        assert {r["state"] for r in scan} == {"DISABLED"}
    finally:
        sim.send_signal(signal.SIGINT)
        sim.communicate(timeout=15)
    assert sim.returncode == 0


def test_sea_sim_injects_faults_across_processes_through_sea_bus_hub():
    """`sea bus hub` (ours, on loopback) and `sea sim --fault`: node 3 misses every SYNC, node
    5 loses every frame from the start, and the summary counts both."""
    port = free_port()
    hub = subprocess.Popen([sys.executable, "-m", "tools.cli", "bus", "hub", "--port",
                            str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    bus = f"remote:ws://127.0.0.1:{port}"
    try:
        wait_for_port(port, hub)
        sim = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--bus", bus, "--json",
                                "--fault", "nosync:3", "--fault", "drop:5:1"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert "serving 18 modules" in sim.stdout.readline()
        with ModuleGroup(bus, range(1, 19), feedback_timeout=0.05) as group:
            found = group.discover(1.0)
            assert found.missing == (5,)  # its heartbeats are lost too
            fresh = np.array([group.cycle().fresh for _ in range(20)])
        sim.send_signal(signal.SIGTERM)
        out, err = sim.communicate(timeout=20)
    finally:
        hub.terminate()
        hub.wait(10)
    assert not fresh[:, 2].any() and not fresh[:, 4].any()
    assert fresh[:, [i for i in range(18) if i not in (2, 4)]].all()
    summary = json.loads(out.splitlines()[-1])
    assert summary["faults"]["nosync"] == summary["syncs"] == 20
    assert summary["frames_lost"]["FEEDBACK"] == 20 and summary["frames_lost"]["HEARTBEAT"] > 0


def test_the_realtime_loop_holds_100_hz_across_processes(hub):
    """`sea sim --mode realtime` in one process, `sea control --bus remote:... --realtime` in
    another, through the hub: 3 s at 100 Hz with no module lost, most feedback back within the
    cycle's deadline, and no more periods skipped than the run itself allows (half). How close
    to 100 Hz it keeps, and how much feedback makes the 8 ms deadline, are speed figures of the
    transport, measured by bench/remote_loop.py and recorded in BENCHMARKS.md, not asserted
    here: on this VM they ranged from 306 to 350 of 350 cycles, and from 0 to 5.1 % of the
    feedback late, between runs of the same code (2026-12-17)."""
    summary = realtime_across(hub, lambda _: hub, 100.0)
    assert summary["loop"]["cycles"] >= 175  # of 350
    assert summary["loop"]["missing_feedback"] < 0.5 * summary["loop"]["module_cycles"]
