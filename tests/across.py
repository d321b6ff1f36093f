"""The realtime loop across two processes, as the tests run it (test_remote, test_cannelloni)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys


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
