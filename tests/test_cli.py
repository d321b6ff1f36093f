"""The `sea` console script: exit codes and messages."""

from __future__ import annotations

import json
import subprocess
import sys


def sea(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_demo_runs_and_reports(tmp_path):
    log = tmp_path / "bus.log"
    r = sea("demo", "--duration", "2", "--json", "--log", str(log))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["modules"] == 18 and s["cycles"] == 200 and s["missing_feedback"] == 0
    assert s["tracking_rms_rad"] < 0.01 and s["torque_minus_k_deflection_max_nm"] <= 1e-3
    assert log.stat().st_size > 10_000


def test_bad_usage_exits_2_and_names_the_problem():
    r = sea("sim", "--bus", "nonsense")
    assert r.returncode == 2 and "'nonsense'" in r.stderr
    r = sea("sim", "--bus", "virtual:x", "--robot", "tripod")
    assert r.returncode == 2 and "tripod" in r.stderr
    r = sea("demo", "--rate", "-5")
    assert r.returncode == 2 and "--rate" in r.stderr
    r = sea("bus", "config", "get", "--bus", "virtual:x", "--node", "1", "spring_k", "3")
    assert r.returncode == 2


def test_help_lists_the_subcommands():
    r = sea("--help")
    assert r.returncode == 0
    for name in ("demo", "sim", "bus"):
        assert name in r.stdout
