"""The `sea` console script: exit codes and messages."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest


def sea(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tools.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_demo_runs_and_reports(tmp_path):
    log, png = tmp_path / "demo.mcap", tmp_path / "shape.png"
    r = sea("demo", "--duration", "2", "--json", "--log", str(log), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["ok"] and s["controller"] == "obstacle-aided" and s["robot"] == "snake18"
    assert s["loop"]["cycles"] == 400 and s["loop"]["missing_feedback"] == 0  # 2 s ramp + 2 s
    # 2 s after the ramp-in is less than one wave period: no whole period to measure yet
    assert s["cycles"] == 0 and s["distance_m"] is None and s["path_length_m"] > 0
    assert log.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"
    assert log.with_suffix(".png").read_bytes()[:4] == b"\x89PNG"  # the run, from above
    r = sea("demo", "--duration", "0.5", "--log", str(log), "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert "obstacle-aided on snake18" in r.stdout
    summary = json.loads(sea("demo", "--duration", "0.5", "--json", "--log", str(log),
                             "--plot", str(png), "--heading", "off").stdout.splitlines()[-1])
    assert summary["ok"] and summary["controller"] == "obstacle-aided"
    assert sea("demo", "--heading", "north").returncode == 2
    assert "NOT THROUGH: after 0.5 s of control the front half is still among the pegs of " \
           "pegs:1" in r.stdout
    # the one command that shows the log in Foxglove, as its last line
    assert r.stdout.strip().splitlines()[-1].split("   ")[0].strip() == (
        f"see it in Foxglove: sea log serve {log}")


def test_the_demos_first_word_says_where_the_snake_left():
    """Far side, a side, backed out, still inside; and on a pile fig7's ends."""
    from tools.cli.demo import pile_verdict, verdict
    from tools.experiments import fig7
    from tools.experiments.fig10 import BACKED_OUT, THROUGH
    run = {"control_time_s": 32.0, "ramp_s": 2.0, "cycles": 4, "progress_m": 1.6}
    words = {end: verdict({**run, "reason": end}, "pegs:1").split(":")[0]
             for end in (f"{THROUGH} past the far side", f"{THROUGH} past a side", BACKED_OUT,
                         "finished")}
    assert list(words.values()) == ["PAST THE FAR SIDE", "OUT BY A SIDE", "BACKED OUT",
                                    "NOT THROUGH"]
    assert "after 30.0 s of control" in verdict({**run, "reason": f"{THROUGH} past the far "
                                                 "side"}, "pegs:1")
    assert [pile_verdict({**run, "reason": end}, "rocks:1").split(":")[0]
            for end in (fig7.OVER, fig7.LEFT_BY_A_SIDE, fig7.BACKED_OUT, "finished")] == [
        "OVER THE PILE", "OUT BY A SIDE", "BACKED OUT", "NOT OVER"]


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
    for name in ("demo", "control", "sim", "bus", "log"):
        assert name in r.stdout


def test_a_bus_that_cannot_open_leaves_no_empty_dump_behind(tmp_path):
    log = tmp_path / "run.log"
    r = sea("bus", "dump", "--bus", "remote:ws://127.0.0.1:9", "-o", str(log), "--count", "1")
    assert r.returncode == 3 and "cannot open" in r.stderr, r.stderr
    assert not log.exists()


def test_a_peg_spec_with_a_bad_number_says_what_a_spec_looks_like():
    r = sea("control", "--sim", "pegs:abc", "--duration", "1")
    assert r.returncode == 2 and "invalid literal" not in r.stderr
    assert "SEED must be an integer, not 'abc'" in r.stderr
    assert "pegs:SEED[:SPACING[:RADIUS]]" in r.stderr
    r = sea("control", "--sim", "pegs3d:1:x", "--duration", "1")
    assert r.returncode == 2 and "SPACING must be a number" in r.stderr and "pegs3d:" in r.stderr


def test_sea_control_help_gives_the_exit_codes_it_uses():
    text = " ".join(sea("control", "--help").stdout.split())
    assert "3 for the environment (a bus that cannot be opened, modules missing at discovery" \
        in text
    assert "a safe stop, modules missing" not in text


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc, where no "
                    "file can be created")
def test_a_log_path_that_cannot_be_written_is_the_environment_exit_3():
    r = sea("control", "--sim", "ideal", "--duration", "0.5", "--log", "/proc/x.mcap")
    assert r.returncode == 3, r.stderr
    assert "/proc/x.mcap: No such file or directory" in r.stderr
    assert "exited with" not in r.stderr and "Traceback" not in r.stderr


def test_demo_names_only_options_it_has():
    for extra in ((), ("--goal", "1,0")):
        r = sea("demo", "--duration", "0", *extra)
        assert r.returncode == 2, r.stderr
        assert "--duration 0: a positive number of seconds" in r.stderr
        assert "--rate" not in r.stderr and "--lost-after" not in r.stderr
        assert "Traceback" not in r.stderr


def test_a_fault_run_and_its_log_read_as_words(tmp_path):
    """A trip in the ramp-in is said as such; counts are words, not Python's dicts; a lockstep
    run's log has no lateness to show (not `None/None`)."""
    log = tmp_path / "fault.mcap"
    r = sea("control", "--sim", "ideal", "--duration", "2", "--fault", "busoff:3@0.5", "--log",
            str(log))
    assert r.returncode == 1, r.stderr
    assert "lost module(s) [3] during the 2 s ramp in, 0.5" in r.stdout
    assert "faults injected: busoff 1; frames lost: " in r.stdout and "{" not in r.stdout
    info = sea("log", "info", str(log))
    assert info.returncode == 0 and "None" not in info.stdout and "lateness" not in info.stdout
    assert "execution p50/p99 " in info.stdout


def test_render_of_a_log_without_a_world_says_which_runs_have_one(tmp_path):
    from tools.logs.run_log import McapLog
    path = tmp_path / "hub-run.mcap"
    log = McapLog(path, process=False)
    log.write("/events", 0.0, {"level": "info", "kind": "start", "text": "a run"})
    log.close()
    r = sea("log", "render", str(path), "-o", str(tmp_path / "x.png"))
    assert r.returncode == 2
    assert "only a run in one of the embedded simulator's worlds" in r.stderr
    assert "version" not in r.stderr


def test_candump_decodes_from_the_venvs_path_as_cantools_does(run_log, tmp_path):
    """`sea log candump --decode` and `sea bus decode`, run by the venv's own `sea` with no venv
    on PATH, print what `python -m cantools decode --single-line` prints for the same frames."""
    sea_bin = Path(sys.executable).parent / "sea"
    bare = {**os.environ, "PATH": "/usr/bin:/bin"}
    plain = sea("log", "candump", str(run_log)).stdout
    cantools = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line",
                               sea("bus", "dbc").stdout.strip()], input=plain,
                              capture_output=True, text=True, timeout=120)
    assert cantools.returncode == 0 and " :: HEARTBEAT_1(state: DISABLED" in cantools.stdout
    ours = subprocess.run([str(sea_bin), "log", "candump", str(run_log), "--decode"],
                          capture_output=True, text=True, timeout=120, env=bare)
    assert ours.returncode == 0, ours.stderr
    assert ours.stdout == cantools.stdout and len(ours.stdout.splitlines()) > 100
    (tmp_path / "run.log").write_text(plain)
    from_file = subprocess.run([str(sea_bin), "bus", "decode", str(tmp_path / "run.log")],
                               capture_output=True, text=True, timeout=120, env=bare)
    assert from_file.returncode == 0 and from_file.stdout == cantools.stdout
