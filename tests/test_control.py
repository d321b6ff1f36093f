"""The control daemon (`sea control`), its MCAP logs and `sea log`, end to end."""

from __future__ import annotations

import json
import os
from collections import Counter
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tools.cli import main
from tools.logs.reader import is_finished, read_messages

from across import free_port, wait_for_port

SEA = [sys.executable, "-m", "tools.cli"]
STALL_PROOF = ["--watchdog-ms", "1000", "--lost-after", "50"]  # see the realtime test
ROOT = Path(__file__).resolve().parents[1]


def sea(*argv: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([*SEA, *argv], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def topics(path) -> dict[str, int]:
    out: dict[str, int] = {}
    for topic, _, _ in read_messages(path, decode=set()):  # counted, not decoded
        out[topic] = out.get(topic, 0) + 1
    return out


@pytest.mark.slow
def test_the_realtime_daemon_starts_every_time():
    """Discovery returns on the boot-up frame (state BOOT); the daemon waits for the modules
    to leave BOOT before it checks that they are DISABLED, so a start never races them."""
    from controller.registry import build
    from tools.daemon.session import Session, run_session

    for attempt in range(20):  # (a short still phase: what is raced comes before it)
        s = run_session(Session(build("serpenoid"), sim="pegs:1", realtime=True,
                                duration=0.05, ramp=0.0, still=0.05))
        assert s["exit"] == 0 and s["reason"] == "finished", (attempt, s["reason"])


def test_the_daemon_runs_the_embedded_snake_and_logs_it(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    code = main(["control", "--sim", "pegs:1", "--duration", "2", "--ramp", "0.5",
                 "--log", str(log), "--json"])
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == 0 and summary["ok"] and summary["reason"] == "finished"
    assert summary["loop"]["cycles"] == 250 and summary["loop"]["missing_feedback"] == 0
    assert summary["cycles"] == 0 and summary["distance_m"] is None  # under one wave period
    assert summary["path_length_m"] > 0 and summary["measured_from_s"] == 0.5
    counts = topics(log)
    assert is_finished(log)
    assert counts["/shape"] == 250 and counts["/joints"] == 300  # /joints: the ramp-out too
    joints = [(t, m) for topic, t, m in read_messages(log, {"/joints"})]
    assert Counter(m["phase"] for _, m in joints) == {"run": 250, "stop": 50}
    # ramp-in 0.5 s and 2 s of control, then the 0.5 s ramp-out: its last cycle at 100 Hz
    assert joints[-1][0] == pytest.approx(3.0 - 0.01)
    assert joints[0][1]["names"] == [f"module {n}" for n in range(1, 19)]
    phases = Counter(m["phase"] for topic, _, m in read_messages(log, {"/loop"}) if topic == "/loop")
    assert phases == {"start": 1, "run": 250, "stop": 50}  # the pose read, control, ramp-out
    assert counts["/can"] > 0 and counts["/world"] > 0
    # the IMUs' setup and the gyros' calibration (a still second before t = 0), start, stop
    assert counts["/events"] == 4
    assert counts["/imu"] == counts["/chassis"] == 300  # every cycle, the ramp-out's too
    assert main(["log", "info", str(log), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["metadata"]["run"]["controller"] == "three-windows"
    assert info["loop"]["cycles"] == 250 and info["finished"]
    assert info["loop"]["module_cycles"] == 18 * 301


def test_sea_log_exports_plots_and_dumps(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    assert main(["control", "--sim", "free", "--duration", "1", "--ramp", "0.2",
                 "--log", str(log)]) == 0
    capsys.readouterr()
    assert main(["log", "export", str(log), "--csv", "/joints", "-o", str(tmp_path / "j.csv")]) == 0
    header = (tmp_path / "j.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["t", "setpoint[0]", "setpoint[1]"] and "torque[17]" in header
    assert main(["log", "plot", str(log), "--preset", "shape", "-o", str(tmp_path / "s.png")]) == 0
    assert main(["log", "plot", str(log), "--field", "/loop.execution",
                 "-o", str(tmp_path / "l.png")]) == 0
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    assert main(["log", "candump", str(log)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines and all(line.startswith("(") and " vcan0 " in line and "#" in line for line in lines)
    # the shipped DBC decodes the dump (cantools' own command)
    dump = subprocess.run([sys.executable, "-m", "cantools", "decode",
                           str(ROOT / "sea_modules" / "sea_modules.dbc")],
                          input="\n".join(lines[:1000]) + "\n", capture_output=True, text=True)
    assert "FEEDBACK_" in dump.stdout and "torque:" in dump.stdout
    assert "IMU_GYRO_" in dump.stdout and "gyro_z:" in dump.stdout
    assert main(["log", "busload", str(log), "--json"]) == 0
    load = json.loads(capsys.readouterr().out)
    plan = load["schedule"]  # 24 frames a cycle at 100 Hz, and the IMUs' 36: 8030 bits
    assert plan["per_cycle"] == {"SYNC": 1, "GROUP_POS": 5, "FEEDBACK": 18, "IMU_GYRO": 18,
                                 "IMU_ACCEL": 18} and plan["bits_per_cycle"] == 8030
    assert 78 < plan["load_pct"] < 84 and plan["at_double_rate_pct"]["as_is"] > 100
    seconds = {r["second"]: r["load_pct"] for r in load["seconds"]}
    assert seconds[-1] > 70 and 78 < seconds[0] < 84  # the still second (IMU, no setpoints)


def test_bad_controller_input_exits_2_naming_it(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('controller = "three-windows"\nstifness = 3.0\n')
    assert main(["control", "--sim", "free", "--controller", str(bad)]) == 2
    assert "stifness" in capsys.readouterr().err
    broken = tmp_path / "broken.toml"
    broken.write_text('controller = "three-windows\n')
    assert main(["control", "--sim", "free", "--controller", str(broken)]) == 2
    assert "broken.toml" in capsys.readouterr().err
    assert main(["control", "--sim", "free", "--controller", "ten-windows"]) == 2
    assert "valid: serpenoid" in capsys.readouterr().err
    assert main(["control", "--sim", "free", "--robot", "hexapod12",
                 "--controller", "three-windows"]) == 2
    assert "is for snake18" in capsys.readouterr().err

    for bad_registers, named in (('[registers]\nspring_kk = 3\n', "spring_kk"),
                                 ('[registers]\nserial_number = 3\n', "read-only"),
                                 ('[registers]\ntorque_limit = 99\n', "torque_limit")):
        path = tmp_path / "reg.toml"
        path.write_text('controller = "three-windows"\n' + bad_registers)
        assert main(["control", "--sim", "free", "--controller", str(path)]) == 2
        assert named in capsys.readouterr().err
    assert main(["control", "--sim", "free", "--set", "speed_limit"]) == 2
    assert "REGISTER=VALUE" in capsys.readouterr().err


def test_registers_from_toml_and_set_reach_the_modules(tmp_path, capsys):
    """position_max written by the TOML's [registers] clamps what the simulated modules
    track: the 1 rad wave then stays under it. --set overrides the file."""
    def peak(*extra: str) -> float:
        log = tmp_path / "reg.mcap"
        assert main(["control", "--sim", "ideal", "--duration", "2", "--ramp", "0.5",
                     "--no-can-log", "--log", str(log), *extra]) == 0
        return max(max(m["position"]) for t, _, m in read_messages(log, {"/joints"}) if t == "/joints")

    assert peak() > 0.8
    toml = tmp_path / "clamped.toml"
    toml.write_text('controller = "three-windows"\n[registers]\nposition_max = 0.3\n')
    assert peak("--controller", str(toml)) < 0.31
    assert 0.45 < peak("--controller", str(toml), "--set", "position_max=0.5") < 0.51
    capsys.readouterr()


def test_systemd_notify(tmp_path, monkeypatch):
    path = str(tmp_path / "notify")
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    srv.bind(path)
    srv.settimeout(5)
    monkeypatch.setenv("NOTIFY_SOCKET", path)
    assert main(["control", "--sim", "ideal", "--duration", "1.5", "--ramp", "0.1"]) == 0
    got = []
    srv.settimeout(0.2)
    try:
        while True:
            got.append(srv.recv(100).decode())
    except socket.timeout:
        pass
    assert got[0] == "READY=1" and "WATCHDOG=1" in got and got[-1] == "STOPPING=1"


def test_realtime_loop_keeps_its_deadlines(capsys):
    # this VM stalls a bare Python loop by up to 0.1 s now and then (BENCHMARKS.md): a long
    # watchdog and loss window keep such a stall from stopping the run
    assert main(["control", "--sim", "ideal", "--realtime", "--rate", "100", "--duration", "1",
                 "--ramp", "0.2", "--watchdog-ms", "1000", "--lost-after", "50", "--json"]) == 0
    loop = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["loop"]
    # a late cycle skips the periods it missed (phase kept): run + skipped = 120 periods
    assert loop["cycles"] + loop["overruns"] == 120 and loop["overruns"] <= 10
    assert loop["period_us_p50"] == pytest.approx(10000, rel=0.05)
    assert loop["lateness_us_p50"] < 2000


@pytest.fixture
def reaped():
    """Register a daemon a test starts: killed at the end if it still runs (a test that failed
    before it stopped it leaves no `--duration inf` run behind; its writer then finishes)."""
    started: list[subprocess.Popen] = []
    yield started.append
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def wait_for_messages(log: Path, topic: str, count: int, timeout: float = 30) -> None:
    end = time.time() + timeout
    while time.time() < end:
        if log.exists() and sum(1 for _ in read_messages(log, {topic})) >= count:
            return
        time.sleep(0.2)
    raise AssertionError(f"{log} never had {count} {topic} messages")


@pytest.mark.slow
def test_sigterm_mid_run_finishes_the_log(tmp_path, reaped):
    log = tmp_path / "term.mcap"
    # what is tested is the stop and the log; the rate of a 2 s realtime run on a loaded
    # 2-core machine (this test polls the file beside it) is the realtime tests' business
    proc = sea("control", "--sim", "free", "--realtime", "--duration", "inf", "--log", str(log),
               *STALL_PROOF, "--max-overrun-fraction", "0.5")
    reaped(proc)
    wait_for_messages(log, "/joints", 200)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, out + err
    assert "stopped" in out and is_finished(log)
    kinds = [m["kind"] for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    # the IMUs' setup and the gyros' calibration come first, then the run
    assert kinds[:3] == ["imu", "imu", "start"] and kinds[-1] == "stop"


@pytest.mark.slow
def test_sigkill_mid_run_then_recover(tmp_path, reaped, capsys):
    """Killed with its log writer (the whole process group), a run leaves an unfinished log that
    reads up to its last chunk and that `sea log recover` finishes."""
    log, fixed = tmp_path / "killed.mcap", tmp_path / "fixed.mcap"
    proc = sea("control", "--sim", "free", "--realtime", "--duration", "inf", "--log", str(log),
               *STALL_PROOF, start_new_session=True)
    reaped(proc)
    wait_for_messages(log, "/joints", 300)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert not is_finished(log)
    assert main(["log", "info", str(log)]) == 0  # reads an unfinished file
    assert "UNFINISHED" in (out := capsys.readouterr().out) and "killed?" in out
    assert main(["log", "recover", str(log), "-o", str(fixed)]) == 0
    assert is_finished(fixed)
    from mcap.reader import make_reader
    with open(fixed, "rb") as f:  # a finished file: the summary reads, with every channel
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count >= 300 * 3
    assert {c.topic for c in summary.channels.values()} >= {"/joints", "/shape", "/loop",
                                                              "/scene", "/tf", "/log"}
    topics = [c.topic for c in summary.channels.values()]
    assert len(topics) == len(set(topics))  # each channel once
    # every record copied as it was: Foxglove's protobuf messages decode, the same as before
    killed = [(tp, t) for tp, t, _ in read_messages(log, {"/scene", "/joints"})]
    assert [(tp, t) for tp, t, _ in read_messages(fixed, {"/scene", "/joints"})] == killed
    scenes = [m for _, _, m in read_messages(fixed, {"/scene"})]
    assert scenes and all(len(m["entities"]) >= 18 for m in scenes)


@pytest.mark.slow
def test_a_killed_daemon_leaves_its_writer_to_finish_the_log(tmp_path, reaped, capsys):
    """SIGKILL to the daemon alone: the log writer sees its pipe close and finishes the file,
    which then has a summary and everything handed over before the kill; `sea log info` says
    the run wrote no ending, and `sea log recover` copies each channel once (the summary's
    copies of the schemas and channels are not the data's)."""
    log = tmp_path / "orphan.mcap"
    proc = sea("control", "--sim", "free", "--realtime", "--duration", "inf", "--log", str(log),
               *STALL_PROOF)
    reaped(proc)
    wait_for_messages(log, "/joints", 300)
    proc.kill()
    proc.wait(timeout=10)
    end = time.time() + 10
    while not is_finished(log) and time.time() < end:
        time.sleep(0.1)
    assert is_finished(log)
    from mcap.reader import make_reader
    with open(log, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count >= 300 * 3
    assert main(["log", "info", str(log)]) == 0
    assert "finished, but the run ended without a stop record (killed?)" in \
        capsys.readouterr().out
    fixed = tmp_path / "fixed.mcap"
    assert main(["log", "recover", str(log), "-o", str(fixed)]) == 0
    with open(log, "rb") as f, open(fixed, "rb") as g:
        before, after = make_reader(f).get_summary(), make_reader(g).get_summary()
    assert len(after.channels) == len(before.channels) and len(after.schemas) == len(
        before.schemas)
    assert after.statistics.message_count == before.statistics.message_count


@pytest.fixture
def hub():
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "can_remote", "-H", "127.0.0.1", "-p",
                             str(port), "-i", "virtual", "-c", f"hub{port}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for_port(port, proc, timeout=10)
    yield f"remote:ws://127.0.0.1:{port}"
    proc.kill()
    proc.wait()




def test_daemon_and_simulator_in_separate_processes(hub, tmp_path):
    sim = sea("sim", "--bus", hub, "--world", "hex:0.25", "--json", "--wave-period", "0.5")
    try:
        time.sleep(1.5)
        log = tmp_path / "two.mcap"
        ctl = sea("control", "--bus", hub, "--lockstep", "--duration", "1.5", "--ramp", "0.3",
                  "--log", str(log), "--json")
        out, err = ctl.communicate(timeout=120)
        assert ctl.returncode == 0, err
        summary = json.loads(out.strip().splitlines()[-1])
        assert summary["loop"]["cycles"] == 180 and summary["loop"]["missing_feedback"] == 0
        assert topics(log)["/can"] > 0
    finally:
        sim.send_signal(signal.SIGINT)
        sim_out, _ = sim.communicate(timeout=30)
    # the simulator's own summary: sim.world.progress over whole periods of --wave-period
    served = json.loads(sim_out.strip().splitlines()[-1])
    assert served["world"] == "hex:0.25" and served["wave_period_s"] == 0.5
    assert served["cycles"] == int(served["simulated_time"] / 0.5 + 1e-9) >= 3
    assert served["path_length_m"] >= served["distance_m"] >= 0 and "stalled" in served


@pytest.mark.slow
def test_a_killed_simulator_makes_a_safe_stop(hub, tmp_path):
    # realtime across processes through the websocket hub: about 42 frames a cycle, each a
    # websocket message, so 25 Hz rather than 100
    sim = sea("sim", "--bus", hub, "--mode", "realtime", "--rate", "25")
    time.sleep(1.5)
    log = tmp_path / "lost.mcap"
    ctl = sea("control", "--bus", hub, "--rate", "25", "--duration", "inf", "--log", str(log))
    try:
        wait_for_messages(log, "/joints", 60)
    finally:
        sim.kill()
        sim.wait()
    out, err = ctl.communicate(timeout=60)
    assert ctl.returncode == 1, (out, err)
    events = [m for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    assert any(e["kind"] == "lost" and e["level"] == "error" for e in events), events
    assert is_finished(log)


def test_a_tripped_module_makes_a_safe_stop(tmp_path, capsys):
    """An e-stop pressed by someone else mid-run: the modules latch it and report it in their
    status; the daemon stops at once, exit 1, with the event in the log."""
    import threading

    from tools.daemon import loop as control

    log = tmp_path / "estop.mcap"
    real = control.ControlLoop._record

    def record(self, k, fb, *rest):
        if k == 150:
            threading.Thread(target=self.group.estop, daemon=True).start()
        return real(self, k, fb, *rest)

    control.ControlLoop._record = record
    try:
        code = main(["control", "--sim", "ideal", "--duration", "5", "--log", str(log)])
    finally:
        control.ControlLoop._record = real
    assert code == 1 and "tripped" in capsys.readouterr().out
    events = [m for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    assert events[-1]["kind"] == "tripped" and events[-1]["nodes"]


@pytest.mark.slow
def test_the_hexapod_world_served_by_sea_sim_in_another_process(hub, tmp_path):
    """`sea sim --world platform` serves the MuJoCo hexapod (standing) over the hub; the
    daemon drives it from another process; SIGTERM leaves a picture of the world."""
    snap = tmp_path / "hexapod.png"
    sim = sea("sim", "--bus", hub, "--robot", "hexapod12", "--world", "platform:0.03:0.5",
              "--snapshot", str(snap), "--json")
    try:
        time.sleep(1.5)
        ctl = sea("control", "--bus", hub, "--robot", "hexapod12", "--lockstep",
                  "--controller", "hexapod-level", "--duration", "1", "--ramp", "0.2", "--json")
        out, err = ctl.communicate(timeout=120)
        assert ctl.returncode == 0, err
        assert json.loads(out.strip().splitlines()[-1])["loop"]["missing_feedback"] == 0
    finally:
        sim.send_signal(signal.SIGTERM)
        out, err = sim.communicate(timeout=30)
    assert sim.returncode == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["world"] == "platform:0.03:0.5" and summary["simulated_time"] > 1.0
    assert snap.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = sea("sim", "--bus", hub, "--world", "rocks:1", "--record", str(tmp_path / "r.gif"))
    assert bad.wait(timeout=30) == 2 and "planar" in bad.stderr.read()


def test_the_log_backlog_is_bounded_and_loses_nothing(tmp_path):
    """A producer faster than the writer (a lockstep run) waits for it rather than grow its
    batch or the pipe without end; every message still reaches the file."""
    from tools.logs.run_log import BATCH, McapLog
    log = McapLog(tmp_path / "b.mcap")
    joints = {k: [0.123456789] * 18 for k in ("setpoint", "position", "deflection", "torque")}
    deepest, n = 0, 20000
    for k in range(n):
        log.write("/joints", k * 0.01, joints)
        deepest = max(deepest, len(log._batch))
    log.close()
    assert deepest == BATCH - 1  # handed over at BATCH, never more kept
    assert sum(1 for _ in read_messages(tmp_path / "b.mcap", {"/joints"})) == n


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="SCHED_IDLE is Linux's")
def test_a_lockstep_runs_writer_takes_only_idle_time_and_loses_nothing(tmp_path, monkeypatch):
    """`background=True` (the session's for a lockstep run): the writer process runs at
    SCHED_IDLE, and a producer that outruns it still gets every message into the file.
    Without it the writer keeps the caller's policy (a realtime run's)."""
    from tools.logs.run_log import McapLog
    policies = {}
    for background in (True, False):
        path = tmp_path / f"bg-{background}.mcap"
        log = McapLog(path, background=background)
        for k in range(5000):
            log.write("/joints", k * 0.01, {"setpoint": [k * 1e-3] * 18})
        log.flush()
        log.wait_ready()  # the writer has answered "ready": it set its policy before that
        policies[background] = os.sched_getscheduler(log._proc.pid)
        log.close()
        assert sum(1 for _ in read_messages(path, {"/joints"})) == 5000
    assert policies == {True: os.SCHED_IDLE, False: os.sched_getscheduler(0)}
    monkeypatch.setenv("SEA_LOG_BACKGROUND", "0")  # the user's way out
    log = McapLog(tmp_path / "fg.mcap", background=True)
    log.write("/events", 0.0, {"level": "info", "kind": "x", "text": "y"})
    log.wait_ready()
    assert not log.background and os.sched_getscheduler(log._proc.pid) == os.sched_getscheduler(0)
    log.close()


@pytest.mark.skipif(not os.path.exists(f"/proc/{os.getpid()}/stat"), reason="needs /proc")
def test_a_background_writer_is_waited_for_while_it_works_not_when_it_hangs(tmp_path,
                                                                              monkeypatch):
    """A background writer that other load leaves little CPU answers late: while its CPU time
    grows the log waits past ANSWER_WITHIN; a silent one, or a late one in the foreground,
    is an error. Real processes stand in for the writer: one that computes for a second
    before it answers, one that sleeps."""
    import pickle
    from tools.logs import run_log as mcaplog
    monkeypatch.setattr(mcaplog, "ANSWER_WITHIN", 0.2)
    answer = pickle.dumps({"written": 7})
    busy = ("import sys, time\nend = time.process_time() + 1.0\n"
            "while time.process_time() < end: pass\n"
            f"sys.stdout.buffer.write({answer!r}); sys.stdout.flush()")
    asleep = "import time; time.sleep(30)"
    outcomes = {}
    for name, code, background in (("busy, background", busy, True),
                                   ("busy, foreground", busy, False),
                                   ("asleep, background", asleep, True)):
        log = object.__new__(mcaplog.McapLog)
        log.path, log.background = tmp_path / "x.mcap", background
        log._proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE)
        try:
            outcomes[name] = log._answer()
        except RuntimeError as exc:
            outcomes[name] = str(exc)
        finally:
            if log._proc.poll() is None:
                log._proc.kill()
            log._proc.wait()
    assert outcomes["busy, background"] == {"written": 7}
    assert "did not answer within 0.2 s" in outcomes["busy, foreground"]
    assert "did not answer within 0.2 s" in outcomes["asleep, background"]


def test_a_dead_log_writer_is_an_error_not_a_hang(tmp_path):
    from tools.logs.run_log import McapLog
    log = McapLog(tmp_path / "d.mcap")
    log.write("/events", 0.0, {"level": "info", "kind": "x", "text": "before"})
    log.flush()
    log._proc.kill()  # the writer went away
    with pytest.raises(RuntimeError, match="writing .*d.mcap failed"):
        for k in range(200000):
            log.write("/events", k * 0.01, {"level": "info", "kind": "x", "text": "y" * 500})


def test_a_log_that_cannot_be_opened_says_why(tmp_path):
    from tools.logs.run_log import McapLog
    log = McapLog(tmp_path / "missing" / "x.mcap")
    # the writer process could not open it: the OS's error, with the path (exit 3 in `sea`)
    with pytest.raises(FileNotFoundError) as caught:
        log.write("/events", 0.0, {"level": "info", "kind": "x", "text": "y"})
        log.close()
    assert caught.value.filename == str(tmp_path / "missing" / "x.mcap")


def test_the_writer_process_writes_what_the_callers_thread_writes(tmp_path):
    """The same messages written by the writer process and in the caller's thread
    (`process=False`, as `recover` writes) give the same file contents, record for record."""
    from tools.logs.run_log import McapLog
    from tools.logs.reader import read_metadata
    paths = []
    for process in (True, False):
        path = tmp_path / f"log-{process}.mcap"
        log = McapLog(path, {"run": {"robot": "snake18"}}, process=process)
        log.start_clock(1_800_000_000_000_000_000)  # the same wall-clock start for both
        for k in range(3000):
            log.write("/joints", k * 0.01, {"setpoint": [k * 1e-3] * 18})
            if k % 50 == 0:
                log.write("/can", k * 0.01, [(k * 0.01, 0x181, bytes([k % 256] * 8))])
        log.add_metadata("clock", {"mode": "lockstep"})
        log.close()
        paths.append(path)
    assert is_finished(paths[0]) and is_finished(paths[1])
    assert list(read_messages(paths[0])) == list(read_messages(paths[1]))
    assert read_metadata(paths[0]) == read_metadata(paths[1])


def test_the_logs_json_reads_back_as_jsons_does():
    """tools.logs.writer.encode (orjson, json where orjson would differ) against json.dumps, over
    the values a log holds: floats of every size, NaN and infinities, None, numpy scalars."""
    import math

    import numpy as np

    from tools.logs.writer import encode
    rng = np.random.default_rng(3)
    messages = [{"torque": (rng.normal(size=18) * 10.0 ** rng.uniform(-12, 12, 18)).tolist(),
                 "status": rng.integers(0, 64, 18).tolist(), "fresh": [True, False] * 9}
                for _ in range(300)]
    messages += [{"x": [math.nan, 1.0]}, {"x": math.inf, "y": -math.inf}, {"nodes": None},
                 {"t": np.float64(0.25), "n": 3}, {"text": "null and void"},
                 {"x": [5e-324, 1.7976931348623157e308, -0.0, 1e-7, 1e22]}]

    def same(a, b) -> bool:
        return json.dumps(a) == json.dumps(b)  # NaN == NaN here, and -0.0 is not 0.0

    for m in messages:
        assert same(json.loads(encode(m)), json.loads(json.dumps(m))), m
    assert json.loads(encode({"n": np.int64(3)})) == {"n": 3}  # which json refuses
