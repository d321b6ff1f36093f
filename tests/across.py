"""What the tests that run across processes share: a free loopback port and the wait for a
server to listen on it (test_remote, test_dead_peers, test_control, test_imu), and the realtime
loop across two processes (test_remote, test_cannelloni)."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, proc: subprocess.Popen | None = None,
                  timeout: float = 15.0) -> None:
    """Until something listens on 127.0.0.1:`port`; a RuntimeError with its stderr if `proc`
    (the server) exits first, a TimeoutError after `timeout` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the server exited early: "
                               f"{proc.stderr.read() if proc.stderr else proc.returncode}")
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            time.sleep(0.05)
    raise TimeoutError(f"nothing listening on 127.0.0.1:{port}")


def realtime_across(sim_bus: str, client_bus, rate: float) -> dict:
    """`sea sim --bus SIM_BUS --mode realtime` in one process and `sea control --bus ...
    --realtime` in another for 3 s (after a 0.5 s ramp) at `rate`; the control's summary,
    checked to have finished. `client_bus(line)` is the client's spec, from the line `sea sim`
    printed once its modules booted. The VM's stalls (docs/daemon.md, "This VM stalls") must not
    trip the modules: the watchdog and lost-after of the project's other realtime tests, and
    the rate verdict's allowance of half the periods skipped."""
    sim = subprocess.Popen([sys.executable, "-m", "tools.cli", "sim", "--bus", sim_bus, "--mode",
                            "realtime", "--rate", f"{rate:g}"], stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        ready = sim.stdout.readline()
        assert "serving" in ready, ready + sim.stderr.read()
        done = subprocess.run(
            [sys.executable, "-m", "tools.cli", "control", "--bus", client_bus(ready),
             "--realtime", "--rate", f"{rate:g}", "--duration", "3", "--ramp", "0.5", "--json",
             "--quiet", "--max-overrun-fraction", "0.5", "--watchdog-ms", "1000",
             "--lost-after", "50"], capture_output=True, text=True, timeout=60)
    finally:
        sim.send_signal(signal.SIGINT)
        sim.wait(10)
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert done.returncode == 0 and summary["reason"] == "finished", \
        (summary["reason"], summary["loop"], done.stderr)
    assert summary["mode"] == "realtime"
    return summary
