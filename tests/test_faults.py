"""Fault injection in the simulated modules (sim/faults.py) and what the host does about it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from controller.registry import build
from sea_modules import ModuleGroup
from sea_modules.protocol.frames import FEEDBACK
from sim.faults import Fault, parse_fault
from sim.inprocess import pair
from sim.server import SimulatedModules
from tools.control import Session, run_session
from tools.mcaplog import read_messages


def test_fault_specs_parse_and_bad_ones_are_named():
    assert parse_fault("drop:3:0.1@2-5") == Fault("drop", (3,), 0.1, 2.0, 5.0)
    assert parse_fault("silent:all@1") == Fault("silent", None, 1.0, 1.0, math.inf)
    assert parse_fault("corrupt:2,4:0.5") == Fault("corrupt", (2, 4), 0.5)
    reboot = parse_fault("reboot:7@4")
    assert reboot.kind == "reboot" and reboot.nodes == (7,) and reboot.start == 4.0
    for bad in ("melt:3", "drop:3:1.5", "drop:x", "reboot:7", "drop:3@5-2", "drop"):
        with pytest.raises(ValueError, match="--fault"):
            parse_fault(bad)


def test_dropped_feedback_is_missing_at_the_fault_rate_on_that_module_only():
    host, sim = pair(lambda end: SimulatedModules(end, "snake18", mode="lockstep",
                                                  faults=[parse_fault("drop:3:0.2")],
                                                  fault_seed=5))
    fresh = []
    with ModuleGroup(host, range(1, 19), feedback_timeout=0.02) as group:
        group.discover(strict=False)
        group.enable(nodes=[n for n in range(1, 19) if n != 3])
        for _ in range(500):
            fresh.append(group.cycle(np.zeros(18)).fresh)
    host.shutdown()
    sim.bus.shutdown()
    fresh = np.array(fresh)
    others = np.delete(fresh, 2, axis=1)
    assert others.all()
    # 500 draws at 0.8: 3.3 standard deviations either side
    assert 0.74 < fresh[:, 2].mean() < 0.86
    assert sim.faults.counts["drop"] >= (~fresh[:, 2]).sum()


def _run(fault: str, tmp_path, **kw):
    log = tmp_path / "f.mcap"
    summary = run_session(Session(build("three-windows"), sim="ideal", duration=3, ramp=0.5,
                                  faults=[parse_fault(fault)], log=str(log), can_log=False, **kw))
    events = [m for t, _, m in read_messages(log) if t == "/events"]
    return summary, events


def test_a_silent_module_makes_a_safe_stop(tmp_path):
    summary, events = _run("silent:5@1", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "lost module(s) [5]"
    assert summary["faults"]["silent"] > 0
    lost = [e for e in events if e["kind"] == "lost"]
    assert lost and lost[0]["nodes"] == [5]
    assert 1.0 < summary["control_time_s"] < 1.1  # within lost_after (3) cycles of the silence


def test_a_rebooted_module_is_never_driven_on(tmp_path):
    """A module that reboots mid-run comes back DISABLED (limp); the loop stops the robot
    rather than carrying on with it, and does not re-enable it."""
    summary, events = _run("reboot:7@1.5", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "module(s) [7] tripped"
    assert summary["faults"]["reboot"] == 1
    tripped = [e for e in events if e["kind"] == "tripped"]
    assert tripped and tripped[0]["nodes"] == [7]


def test_duplicated_frames_change_nothing(tmp_path):
    summary, _ = _run("duplicate:all:0.3", tmp_path)
    assert summary["exit"] == 0 and summary["loop"]["missing_feedback"] == 0
    assert summary["faults"]["duplicate"] > 1000


def test_malformed_frames_are_counted_and_ignored():
    host, sim = pair(lambda end: SimulatedModules(end, "snake18", mode="lockstep",
                                                  faults=[parse_fault("corrupt:2:0.3")],
                                                  fault_seed=1))
    with ModuleGroup(host, range(1, 19), feedback_timeout=0.02) as group:
        group.discover(strict=False)
        missing = 0
        for _ in range(200):
            fb = group.cycle(np.zeros(18))
            missing += int(~fb.fresh[1])
            assert fb.fresh[np.arange(18) != 1].all()
        invalid = group.counters().invalid_frames
    host.shutdown()
    sim.bus.shutdown()
    assert missing > 20 and invalid >= missing


def test_sea_sim_refuses_a_bad_fault_spec():
    r = subprocess.run([sys.executable, "-m", "tools.cli", "sim", "--bus", "virtual:f",
                        "--fault", "melt:3"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--fault 'melt:3'" in r.stderr


def test_sea_bus_monitor_decodes_the_bus_and_names_malformed_frames(capsys):
    import can as _can
    import threading as _threading

    from tools.cli import main
    with SimulatedModules("virtual:monitor", "snake18"):
        poke = _can.Bus(interface="virtual", channel="monitor")

        def malformed():
            time.sleep(0.2)  # a FEEDBACK from node 4, one byte short
            poke.send(_can.Message(arbitration_id=FEEDBACK.frame_id(4), data=bytes(7),
                                   is_extended_id=False))

        _threading.Thread(target=malformed).start()
        assert main(["bus", "monitor", "--bus", "virtual:monitor", "--duration", "0.6",
                     "--interval", "0.3", "--json"]) == 0
        poke.shutdown()
    last = [json.loads(line) for line in capsys.readouterr().out.splitlines()][-1]
    kinds = {row["kind"]: row for row in last["ids"]}
    assert all(f"HEARTBEAT node {n}" in kinds for n in range(1, 19))
    assert kinds["HEARTBEAT node 1"]["decoded"].startswith("state=1 ")
    assert kinds["FEEDBACK node 4"]["decoded"].startswith("INVALID: ")
