"""What a new user meets first: every expected failure is one line and an exit code of its
class (tools/cli/errors.py), statuses tell the truth, and the README's hub recipe runs as
written."""

from __future__ import annotations

import fcntl
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from controller.registry import build
from tools.daemon.session import Session, run_session
from tools.daemon.stats import LoopStats
from tools.logs.reader import read_messages

ROOT = Path(__file__).resolve().parents[1]
SEA = [sys.executable, "-m", "tools.cli"]
USAGE, ENVIRONMENT = 2, 3


def sea(*args: str, cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([*SEA, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    """A short real log (the embedded planar world, so `render` has a world to draw)."""
    folder = tmp_path_factory.mktemp("log")
    done = sea("control", "--sim", "free", "--duration", "0.5", "--ramp", "0.1",
               "--log", "run.mcap", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / "run.mcap"


@pytest.fixture()
def busy_port():
    """A port something already listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def _rows(log: Path, port: int) -> list[tuple[tuple[str, ...], int, str]]:
    """(arguments, exit code, words the message must hold): the first-contact table."""
    nowhere = "remote:ws://127.0.0.1:1"
    missing = "no-such-folder"
    return [
        (("control", "--bus", "virtual:nobody", "--duration", "1"), ENVIRONMENT,
         "0 module(s) answered"),
        (("control", "--bus", nowhere, "--duration", "1"), ENVIRONMENT, "sea bus hub"),
        (("bus", "scan", "--bus", nowhere), ENVIRONMENT, "sea bus hub"),
        (("control", "--bus", "socketcan:seanone0"), ENVIRONMENT, "cannot open socketcan"),
        (("bus", "scan", "--bus", "socketcan:seanone0"), ENVIRONMENT, "cannot open socketcan"),
        (("sim", "--bus", "socketcan:seanone0"), ENVIRONMENT, "cannot open socketcan"),
        (("bus", "scan", "--bus", "pcan:PCAN_USBBUS1"), ENVIRONMENT, "PCAN-Basic"),
        (("bus", "scan", "--bus", "kvaser:0"), ENVIRONMENT, "CANlib"),
        (("control", "--sim", "ideal", "--rate", "inf"), USAGE, "--rate"),
        (("log", "busload", str(log), "--bitrate", "0"), USAGE, "bit rate"),
        (("control", "--sim", "ideal", "--log", f"{missing}/run.mcap"), ENVIRONMENT,
         "does not exist"),
        (("log", "plot", str(log), "--preset", "shape", "-o", f"{missing}/a.png"), ENVIRONMENT,
         "does not exist"),
        (("log", "export", str(log), "--csv", "/joints", "-o", f"{missing}/a.csv"),
         ENVIRONMENT, "does not exist"),
        (("log", "recover", str(log), "-o", f"{missing}/a.mcap"), ENVIRONMENT,
         "does not exist"),
        (("log", "render", str(log), "-o", f"{missing}/a.gif"), ENVIRONMENT, "does not exist"),
        (("log", "render", "missing.mcap", "-o", "a.gif"), USAGE, "no such file"),
        (("bus", "hub", "--port", str(port)), ENVIRONMENT, "port"),
        (("bus", "hub", "--port", "99999"), USAGE, "0..65535"),
    ]


def test_every_first_contact_failure_is_one_line_and_its_exit_code(run_log, busy_port, tmp_path):
    failed = []
    for args, code, words in _rows(run_log, busy_port):
        done = sea(*args, cwd=tmp_path)
        lines = done.stderr.strip().splitlines()
        if lines and lines[0].startswith("usage: "):  # argparse's own form for a bad value
            lines = lines[1:]
        err = "\n".join(lines)
        if (done.returncode != code or "Traceback" in done.stderr or len(lines) != 1
                or not err.startswith("sea ") or words not in err):
            failed.append(f"sea {' '.join(args)}: exit {done.returncode} (want {code}): {err!r}")
    assert failed == []
    assert not (tmp_path / "run.mcap").exists()  # the bus that would not open left no log


def test_debug_shows_the_traceback_behind_the_message(tmp_path):
    done = sea("--debug", "bus", "scan", "--bus", "remote:ws://127.0.0.1:1", cwd=tmp_path)
    assert done.returncode == ENVIRONMENT
    assert "Traceback" in done.stderr and "ConnectionRefusedError" in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("sea bus scan: cannot open")


class Slow:
    """A real controller that takes 25 ms a step: at 100 Hz every cycle overruns."""

    def __init__(self):
        self.inner = build("serpenoid")

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def step(self, obs, dt):
        time.sleep(0.025)
        return self.inner.step(obs, dt)


def test_a_realtime_run_that_overran_fails_and_the_log_counts_what_the_summary_does(tmp_path):
    log = tmp_path / "slow.mcap"
    summary = run_session(Session(Slow(), sim="ideal", realtime=True, duration=1.0, ramp=0.2,
                                  log=str(log), can_log=False))
    assert summary["exit"] == 1 and summary["reason"].startswith("overran")
    assert "--max-overrun-fraction" in summary["reason"]
    loop = summary["loop"]
    assert loop["overruns"] >= loop["cycles"]  # each 25 ms step skipped two 10 ms periods
    replayed = LoopStats.replay(m for t, _, m in read_messages(log, {"/loop"}) if t == "/loop").summary()
    assert replayed == loop  # `sea log info` counts from the same records, the same way
    events = [m for t, _, m in read_messages(log, {"/events"}) if t == "/events"]
    assert events[-1]["kind"] == "rate" and events[-1]["level"] == "error"
    lenient = run_session(Session(Slow(), sim="ideal", realtime=True, duration=0.5, ramp=0.1,
                                  max_overrun_fraction=1.0))
    assert lenient["exit"] == 0  # the bound is the user's to set


def test_statuses_that_used_to_lie(tmp_path, run_log):
    done = sea("bus", "estop", "--bus", "virtual:empty", cwd=tmp_path)
    assert done.returncode == ENVIRONMENT and "no module answered" in done.stderr
    done = sea("control", "--sim", "ideal", "--fault", "drop:99:0.1", cwd=tmp_path)
    assert done.returncode == USAGE and "node(s) [99]" in done.stderr
    done = sea("control", "--sim", "ideal", "--watchdog-ms", "0", cwd=tmp_path)
    assert done.returncode == USAGE and "--watchdog-ms" in done.stderr
    done = sea("log", "busload", str(run_log), "--bitrate", "-1", cwd=tmp_path)
    assert done.returncode == USAGE and "bit rate" in done.stderr


def test_a_log_that_is_not_one_is_refused_by_every_reader(tmp_path):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + os.urandom(200))
    for args in (("info",), ("recover", "-o", "out.mcap"), ("candump",), ("busload",),
                 ("render", "-o", "out.gif")):
        done = sea("log", args[0], str(garbage), *args[1:], cwd=tmp_path)
        assert done.returncode == USAGE and "not a readable MCAP log" in done.stderr, args
    done = sea("log", "info", str(tmp_path), cwd=tmp_path)
    assert done.returncode == USAGE and "a folder, not a log" in done.stderr
    assert not (tmp_path / "out.mcap").exists()


def _readme_recipe(name: str) -> str:
    text = (ROOT / "README.md").read_text()
    block = re.search(rf"<!-- {name} recipe -->\n(.*?)<!-- end {name} recipe -->", text, re.S)
    assert block, f"the README's {name} recipe is marked <!-- {name} recipe --> ... <!-- end ... -->"
    lines = [ln.strip() for ln in block.group(1).splitlines()]
    return "\n".join(ln for ln in lines if ln and not ln.startswith("```"))


@pytest.mark.parametrize("name, client, log", [
    ("hub", "sea control --bus remote:", "hub-run.mcap"),
    ("cannelloni", "sea control --bus cannelloni:", "tcp-run.mcap"),
])
def test_the_readme_recipes_across_processes_run_word_for_word(tmp_path, name, client, log):
    """Each recipe names a fixed port, as a user would type it: suites side by side take turns
    on it through a lock file. A step that fails ends the recipe (`bash -e`) with its server
    still running: the shell's exit, not its output's end, is waited for, so the failure is
    reported with what it printed rather than as a timeout."""
    recipe = _readme_recipe(name)
    assert client in recipe and "--lockstep" not in recipe
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "sea").write_text(f"#!/bin/sh\nexec {sys.executable} -m tools.cli \"$@\"\n")
    (bin_dir / "sea").chmod(0o755)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PATH": f"{bin_dir}:{os.environ['PATH']}"}
    with open(f"/tmp/shape-compliance-{name}-recipe.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        with open(tmp_path / "out.txt", "w") as out_file, \
                open(tmp_path / "err.txt", "w") as err_file:
            shell = subprocess.Popen(["bash", "-e", "-c", recipe], cwd=tmp_path, env=env,
                                     stdout=out_file, stderr=err_file, start_new_session=True)
            try:
                shell.wait(timeout=120)
            finally:  # the whole session: a step that failed leaves the recipe's `kill` unrun
                try:
                    os.killpg(shell.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
    out, err = (tmp_path / "out.txt").read_text(), (tmp_path / "err.txt").read_text()
    assert shell.returncode == 0, out + err
    assert "18 module(s)" in out and "finished after" in out and "lockstep" in out, out
    assert (tmp_path / log).exists()


def test_every_option_has_help_and_every_command_a_description():
    import argparse

    from tools.cli import build_parser
    missing = []

    def walk(parser: argparse.ArgumentParser, path: str) -> None:
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                if action.metavar != "COMMAND":
                    missing.append(f"{path}: subcommands shown as {action.metavar!r}")
                for name, child in action.choices.items():
                    if not child.description:
                        missing.append(f"{path} {name}: no description")
                    walk(child, f"{path} {name}")
            elif not isinstance(action, (argparse._HelpAction, argparse._VersionAction)):
                if not action.help:
                    missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")
    walk(build_parser(), "sea")
    assert missing == []


def test_benchmarks_open_with_todays_figure_for_each_target():
    """BENCHMARKS.md starts with one table, a row a target (issue 32, item 22), whose every
    command is a script in bench/ with options its parser declares, or `sea`, and whose every
    row is dated."""
    import re
    text = (ROOT / "BENCHMARKS.md").read_text()
    first = text.index("\n## ")
    assert text[first:].startswith("\n## Today's figure for each target")
    table = text[first:text.index("\n## ", first + 1)]
    rows = [r for r in table.splitlines() if r.startswith("| ") and not r.startswith("| target")]
    assert len(rows) >= 10
    options: dict[str, set] = {}
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 5, row
        assert re.fullmatch(r"2026-\d\d-\d\d.*", cells[4]), row
        command = cells[3].strip("`").split("`")[0]
        if command.startswith("python bench/"):
            script, *words = command.split()[1:]
            options.setdefault(script, set()).update(w for w in words if w.startswith("--"))
        else:
            assert "sea " in command, row
    for script, opts in options.items():  # each option one the script's parser declares
        source = (ROOT / script).read_text()
        declared = set(re.findall(r"add_argument\(\s*\"(--[a-z-]+)\"", source))
        assert opts <= declared, (script, opts - declared)
