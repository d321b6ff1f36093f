"""Fault injection in the simulated modules (sim/module/faults.py) and what the host does about
it."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from controller.registry import build
from sea_modules.bus import open_bus
from sea_modules import ModuleGroup
from sea_modules.protocol import HEARTBEAT, NMT, SYNC, FaultCode, Nmt, State
from sea_modules.protocol.frames import FEEDBACK
from sim.module.faults import Fault, parse_fault
from sim.bus.inprocess import pair
from sim.bus.server import SimulatedModules
from tools.daemon.embedded import Embedded
from tools.daemon.session import Session, run_session
from tools.cli.log import frames as log_frames
from tools.logs.reader import read_messages


def test_fault_specs_parse_and_bad_ones_are_named():
    assert parse_fault("drop:3:0.1@2-5") == Fault("drop", (3,), 0.1, 2.0, 5.0)
    assert parse_fault("silent:all@1") == Fault("silent", None, 1.0, 1.0, math.inf)
    assert parse_fault("corrupt:2,4:0.5") == Fault("corrupt", (2, 4), 0.5)
    assert parse_fault("delay:2:0.015@1-2") == Fault("delay", (2,), 0.015, 1.0, 2.0)
    assert parse_fault("spike:3:-4@1") == Fault("spike", (3,), -4.0, 1.0)
    assert parse_fault("busoff:4@1-1.5") == Fault("busoff", (4,), 1.0, 1.0, 1.5)
    reboot = parse_fault("reboot:7@4")
    assert reboot.kind == "reboot" and reboot.nodes == (7,) and reboot.start == 4.0
    for bad in ("melt:3", "drop:3:1.5", "drop:x", "reboot:7", "drop:3@5-2", "drop",
                "delay:3", "delay:3:-1", "spike:3", "stuck:3:2", "busoff:3:1", "nosync:3:2"):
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
    fresh = np.array(fresh)
    others = np.delete(fresh, 2, axis=1)
    assert others.all()
    # 500 draws at 0.8: 3.3 standard deviations either side
    assert 0.74 < fresh[:, 2].mean() < 0.86
    assert sim.faults.counts["drop"] >= (~fresh[:, 2]).sum()


def _run(fault: str, tmp_path, **kw):
    log = tmp_path / "f.mcap"
    sim = Embedded("ideal", faults=[parse_fault(fault)])
    summary = run_session(Session(build("three-windows"), sim=sim, duration=3, ramp=0.5,
                                  log=str(log), can_log=False, **kw))
    events = [m for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    return summary, events


def _run_on(fault: str, tmp_path, controller: str = "serpenoid", **kw):
    """The daemon on modules that outlive it, so the test can look at them afterwards; the
    serpenoid moves every lateral (odd) joint. Returns (summary, events, the modules, the log)."""
    modules = pair(lambda end: SimulatedModules(end, "snake18", mode="lockstep",
                                                faults=[parse_fault(f) for f in fault.split()]))
    log = tmp_path / "f.mcap"
    summary = run_session(Session(build(controller), sim=Embedded("ideal", running=modules),
                                  duration=3, ramp=0.5, log=str(log), **kw))
    events = [m for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    modules[0].shutdown()
    return summary, events, modules[1], log


def _kinds(events) -> list[str]:
    return [e["kind"] for e in events]


def test_a_silent_module_makes_a_safe_stop_within_two_cycles_of_detection(tmp_path):
    summary, events, sim, log = _run_on("silent:5@1", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "lost module(s) [5]"
    assert summary["lost_after"] == 5  # the modules' 50 ms watchdog at 100 Hz
    assert sim.faults.counts["silent"] > 0
    lost = [e for e in events if e["kind"] == "lost"]
    assert lost and lost[0]["nodes"] == [5] and lost[0]["level"] == "error"
    # on the wire: SYNCs between node 5's last FEEDBACK and the NMT disable of every module
    frames = list(log_frames(str(log)))
    last_fb = max(k for k, (_, fid, _) in enumerate(frames) if fid == FEEDBACK.frame_id(5))
    disable = NMT.encode(command=int(Nmt.DISABLE), node=0)
    stop = next(k for k, (_, fid, data) in enumerate(frames)
                if k > last_fb and fid == NMT.frame_id() and data == disable)
    syncs = sum(1 for _, fid, _ in frames[last_fb:stop] if fid == SYNC.frame_id())
    assert 5 <= syncs <= 5 + 2, syncs  # detected after 5 missing cycles, stopped within 2
    assert (sim.firmware.state == int(State.DISABLED)).all()


def test_a_rebooted_module_is_never_driven_on(tmp_path):
    """A module that reboots mid-run comes back DISABLED (limp); the loop stops the robot
    rather than carrying on with it, and never sends an enable after the reboot."""
    summary, events, sim, log = _run_on("reboot:7@1.5", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "module(s) [7] tripped"
    assert sim.faults.counts["reboot"] == 1
    tripped = [e for e in events if e["kind"] == "tripped"]
    assert tripped and tripped[0]["nodes"] == [7]
    frames = list(log_frames(str(log)))
    boot = next(k for k, (_, fid, data) in enumerate(frames)
                if fid == HEARTBEAT.frame_id(7) and data[0] == int(State.BOOT))
    enables = [k for k, (_, fid, data) in enumerate(frames)
               if fid == NMT.frame_id() and data[0] == int(Nmt.ENABLE)]
    assert enables and max(enables) < boot
    assert sim.firmware.state[6] == int(State.DISABLED)


def test_delayed_feedback_is_stale_and_not_used(tmp_path):
    """Node 5's frames arrive 1.5 periods late for 3 cycles: each arrives in the next cycle with
    the previous cycle's echo, so it is counted stale and not used; the run goes on."""
    summary, events, sim, log = _run_on("delay:5:0.015@1-1.03", tmp_path)
    assert summary["exit"] == 0, summary["reason"]
    # FEEDBACK only: a heartbeat (wall-clock timed) may fall in the window too
    assert sim.faults.delayed["FEEDBACK"] == 3
    assert summary["driver"]["stale_feedback"] == 3
    assert summary["loop"]["missing_feedback"] == 3
    joints = [m for t, _, m in read_messages(log, {"/joints"}) if t == "/joints"]
    unused = [k for k, m in enumerate(joints) if not m["fresh"][4]]
    assert len(unused) == 3 and all(not any(not f for i, f in enumerate(m["fresh"]) if i != 4)
                                    for m in joints)
    for k in unused:  # the values of a cycle without fresh feedback are the last good ones
        assert joints[k]["torque"][4] == joints[k - 1]["torque"][4]


def test_feedback_delayed_for_good_makes_the_module_lost(tmp_path):
    summary, events, _, _ = _run_on("delay:5:0.015@1", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "lost module(s) [5]"
    assert summary["driver"]["stale_feedback"] >= 4


def test_a_module_that_went_bus_off_is_a_safe_stop_and_stays_in_fault(tmp_path):
    summary, events, sim, _ = _run_on("busoff:4@1-1.02", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "module(s) [4] tripped"
    assert sim.firmware.state[3] == int(State.FAULT)
    assert sim.firmware.fault[3] == int(FaultCode.BUS_OFF)
    summary, _, _, _ = _run_on("busoff:4@1", tmp_path)  # never back: lost
    assert summary["exit"] == 1 and summary["reason"] == "lost module(s) [4]"


def test_a_stuck_output_encoder_trips_the_module(tmp_path):
    summary, events, sim, _ = _run_on("stuck:5@1", tmp_path)  # a lateral joint, moving
    assert summary["exit"] == 1 and summary["reason"] == "module(s) [5] tripped"
    assert sim.firmware.fault[4] == int(FaultCode.ENCODER)
    # once the motor has turned 1.5 x 7 / 20 = 0.525 rad past the frozen reading (the wave's
    # amplitude is 1 rad, its period 6.3 s): within a third of a period
    assert 1.0 < summary["control_time_s"] < 3.0


def test_a_torque_spike_beyond_belief_is_not_used(tmp_path):
    """20 N m through a spring whose motor slips at 7: not believed, counted, missing; two
    cycles of it pass, five make the module lost."""
    summary, events, _, _ = _run_on("spike:3:20@1-1.02", tmp_path)
    assert summary["exit"] == 0
    assert summary["loop"]["implausible"] == 2 and summary["loop"]["missing_feedback"] == 2
    assert [e["nodes"] for e in events if e["kind"] == "implausible"] == [[3], [3]]
    summary, _, _, _ = _run_on("spike:3:20@1", tmp_path)
    assert summary["exit"] == 1 and summary["reason"] == "lost module(s) [3]"


def test_a_plausible_torque_spike_moves_setpoints_no_faster_than_the_speed_limit(tmp_path):
    summary, events, _, log = _run_on("spike:3:6@1-1.3", tmp_path,
                                      controller="whole-body-admittance")
    assert summary["exit"] == 0 and summary["loop"]["implausible"] == 0
    sp = np.array([m["setpoint"] for t, _, m in read_messages(log, {"/joints"}) if t == "/joints"])
    assert np.abs(np.diff(sp, axis=0)).max() <= 6.0 * 0.01 + 1e-9  # speed_limit x dt


def test_missed_and_late_syncs_are_missing_feedback_counted_one_for_one(tmp_path):
    summary, _, sim, _ = _run_on("nosync:8:0.1@1-2 latesync:9:0.015@2-2.03", tmp_path)
    assert summary["exit"] == 0, summary["reason"]
    counts = sim.faults.counts
    assert counts["nosync"] > 3 and counts["latesync"] == 3
    assert summary["loop"]["missing_feedback"] == counts["nosync"] + counts["latesync"]
    assert summary["driver"]["stale_feedback"] == counts["latesync"]  # answered, too late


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
    assert missing > 20 and invalid >= missing


def test_sea_sim_refuses_a_bad_fault_spec():
    r = subprocess.run([sys.executable, "-m", "tools.cli", "sim", "--bus", "virtual:f",
                        "--fault", "melt:3"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--fault 'melt:3'" in r.stderr


def test_sea_bus_monitor_decodes_the_bus_and_names_malformed_frames(capsys):
    import can as _can
    import threading as _threading

    from tools.cli import main
    with open_bus("virtual:monitor") as bus, SimulatedModules(bus, "snake18"):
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


def test_a_delayed_modules_frames_stay_in_order_when_the_delay_ends():
    """Frames sent after a delay window ends queue behind the ones still held: the module's
    frames leave in the order it sent them."""
    from sim.module.faults import FaultInjector
    out = []
    inj = FaultInjector([Fault("delay", (5,), 0.015, 1.0, 1.03)],
                        lambda arb, data: out.append(data))
    inj.bind(np.arange(1, 19), np.full(18, 20.0))
    ticks = dict(reboot=None, bus_off=None, late_sync=None)
    inj.tick(1.02, **ticks)
    inj.send(FEEDBACK.frame_id(5), b"A")  # delayed to 1.035
    inj.tick(1.03, **ticks)  # the window has ended
    inj.send(FEEDBACK.frame_id(5), b"B")  # not delayed itself, but behind A
    inj.send(FEEDBACK.frame_id(6), b"C")  # another module: not held at all
    inj.tick(1.03, **ticks)
    assert out == [b"C"]
    inj.tick(1.04, **ticks)
    assert out == [b"C", b"A", b"B"]
