"""A peer that goes away mid-run is one line (issue 32, items 5 to 7): the cannelloni stream's
server killed behind `sea control`, the hub killed behind `sea control` and `sea sim`, a client
killed at the hub. Each says which peer went, the run's summary so far and the finished log's
path, exits 1, and prints no traceback."""

from __future__ import annotations

import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from sea_modules.bus import open_bus
from tools.cli import main
from tools.logs.reader import is_finished, read_messages

from across import free_port

ROOT = Path(__file__).resolve().parents[1]


def sea(*argv: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "tools.cli", *argv], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def first_line(proc: subprocess.Popen, timeout: float = 30) -> str:
    """The process's first line of output (it says where it serves)."""
    end = time.time() + timeout
    line = proc.stdout.readline()
    assert line and time.time() < end, proc.stderr.read()
    return line


def until_logged(log: Path, count: int = 300, timeout: float = 60) -> None:
    end = time.time() + timeout
    while time.time() < end:
        if log.exists() and sum(1 for _ in read_messages(log, {"/joints"})) >= count:
            return
        time.sleep(0.2)
    raise AssertionError(f"{log} never had {count} /joints messages")


def no_traceback(*texts: str) -> None:
    for text in texts:
        assert "Traceback" not in text and "Exception ignored" not in text, text


def the_loss(ctl: subprocess.Popen, log: Path, peer: str) -> None:
    """`sea control`'s end when its bus's peer has gone: one line naming it, the summary, the
    log (finished, with the run's ending), exit 1."""
    out, err = ctl.communicate(timeout=60)
    assert ctl.returncode == 1, (out, err)
    no_traceback(out, err)
    first = out.splitlines()[0]
    assert first.startswith(f"sea control: lost the bus ({peer}") and " s of control" in first
    assert f"  log: {log}" in out.splitlines() and "loop: " in out
    assert is_finished(log)
    events = [m for _, _, m in read_messages(log, {"/events"})]
    assert events[-1]["kind"] == "bus" and peer in events[-1]["text"]
    assert [e["kind"] for e in events].count("error") == 0  # the bus's loss, said once


@pytest.mark.slow
def test_the_stream_server_killed_behind_the_daemon(tmp_path):
    port = free_port()
    sim = sea("sim", "--bus", f"cannelloni-server:127.0.0.1:{port}")
    try:
        first_line(sim)
        log = tmp_path / "tcp.mcap"
        ctl = sea("control", "--bus", f"cannelloni:127.0.0.1:{port}", "--duration", "inf",
                  "--log", str(log))
        until_logged(log)
    finally:
        sim.kill()
        sim.wait()
    the_loss(ctl, log, f"the cannelloni server at 127.0.0.1:{port} closed the connection")


@pytest.mark.slow
def test_the_hub_killed_behind_the_daemon_and_the_simulator(tmp_path):
    port = free_port()
    hub = sea("bus", "hub", "--port", str(port))
    first_line(hub)
    bus = f"remote:ws://127.0.0.1:{port}"
    sim = sea("sim", "--bus", bus)
    first_line(sim)
    log = tmp_path / "hub.mcap"
    ctl = sea("control", "--bus", bus, "--duration", "inf", "--log", str(log))
    try:
        until_logged(log)
    finally:
        hub.kill()
        hub.wait()
    the_loss(ctl, log, f"the hub at ws://127.0.0.1:{port}/ went away")
    out, err = sim.communicate(timeout=60)
    assert sim.returncode == 1, (out, err)
    no_traceback(out, err)
    last = out.strip().splitlines()[-1]
    assert last.startswith(f"sea sim: the hub at ws://127.0.0.1:{port}/ went away (")
    assert "stopped after " in last and " SYNCs, " in last


def test_a_client_killed_at_the_hub_is_one_line(capfd):
    """A client whose socket resets (a killed process with unread data) costs the hub one line
    on stderr; the other clients are still served."""
    port = free_port()
    hub = sea("bus", "hub", "--port", str(port))
    try:
        first_line(hub)
        gone, other = (open_bus(f"remote:ws://127.0.0.1:{port}") for _ in range(2))
        for _ in range(200):  # frames the first never reads
            other.send(can.Message(arbitration_id=0x100, data=bytes(8), is_extended_id=False))
        time.sleep(0.3)
        gone.socket.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        gone.socket.close()  # a reset, as a SIGKILL with unread data gives
        gone.shutdown()
        time.sleep(0.5)
        third = open_bus(f"remote:ws://127.0.0.1:{port}")
        other.send(can.Message(arbitration_id=0x101, data=b"\x01", is_extended_id=False))
        got = third.recv(2.0)
        assert got is not None and got.arbitration_id == 0x101  # still serving
        other.shutdown()
        third.shutdown()
    finally:
        hub.send_signal(signal.SIGINT)
        out, err = hub.communicate(timeout=30)
    no_traceback(out, err)
    lines = [line for line in err.splitlines() if line]
    assert len(lines) == 1 and "went away (Connection reset by peer); serving the others" \
        in lines[0]


def test_the_log_of_a_lost_bus_reads_as_ended(tmp_path, capsys):
    """`sea log info` takes the bus's loss as the run's ending (not 'killed?')."""
    from tools.logs.run_log import McapLog
    path = tmp_path / "lost.mcap"
    log = McapLog(path, process=False)
    log.write("/events", 0.0, {"level": "info", "kind": "start", "text": "a run"})
    log.write("/events", 1.0, {"level": "error", "kind": "bus", "text": "the bus failed"})
    log.close()
    assert main(["log", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "finished, 1.00 s" in out and "killed?" not in out
