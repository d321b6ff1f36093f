"""Sweeps (tools/experiments/sweep.py): the results store that resumes, the same rows on the
local pool and on Ray, failures and Ctrl-C, and Ray kept on 127.0.0.1."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tools.experiments import sweep
from tools.experiments.runner import run_trials
from tools.experiments.trial import Trial, TrialError
from tools.experiments.store import ResultStore, StoreError

try:
    import ray  # noqa: F401
    HAVE_RAY = True
except ImportError:
    HAVE_RAY = False
needs_ray = pytest.mark.skipif(not HAVE_RAY, reason="Ray is not installed (the [cluster] extra)")
SEA = [sys.executable, "-m", "tools.cli"]
GRID = ["--axis", "spacing=0.2,0.3", "--axis", "peg_friction=0.1,0.3",
        "--controllers", "three-windows", "--trials", "1", "--time", "4"]


def sweep_cli(out: Path, *extra: str) -> dict:
    done = subprocess.run([*SEA, "experiment", "sweep", *GRID, "--out", str(out), "--json",
                           "--no-progress", *extra], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    first, *rest = done.stdout.splitlines()
    return {"said": first, **json.loads(rest[-1])}


def table(path: Path) -> dict[str, dict]:
    """The store's rows by key, without what differs by nature (engine, wall time)."""
    with open(path, newline="") as f:
        return {r["key"]: {k: v for k, v in r.items() if k not in ("engine", "wall_s")}
                for r in csv.DictReader(f)}


def listening_beyond_loopback() -> set[str]:
    """This network namespace's listening TCP sockets on any address but 127.0.0.1 / ::1."""
    found = set()
    for name, loop in (("/proc/net/tcp", "0100007F"), ("/proc/net/tcp6",
                                                         "00000000000000000000000001000000")):
        try:
            lines = Path(name).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            address = local.split(":")[0]
            if state == "0A" and address != loop and not address.endswith("0100007F"):
                found.add(local)
    return found


def ray_processes() -> list[str]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                name = (p / "comm").read_text().strip()
            except OSError:
                continue
            if name in ("raylet", "gcs_server") or name.startswith("ray::"):
                out.append(f"{p.name} {name}")
    return out


@needs_ray
def test_a_two_by_two_sweep_gives_the_same_rows_on_ray_and_on_the_local_pool(tmp_path):
    before = listening_beyond_loopback()
    seen: set[str] = set()
    stop = threading.Event()

    def watch():  # every socket that listens beyond loopback while Ray runs
        while not stop.is_set():
            seen.update(listening_beyond_loopback() - before)
            time.sleep(0.05)
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        on_ray = sweep_cli(tmp_path / "ray", "--engine", "ray", "--jobs", "2")
    finally:
        stop.set()
        watcher.join()
    local = sweep_cli(tmp_path / "local", "--jobs", "2")
    a, b = table(tmp_path / "ray/sweep/results.csv"), table(tmp_path / "local/sweep/results.csv")
    assert len(a) == 4 and a == b
    assert all(r["error"] == "" and r["metric.path_length_m"] for r in a.values())
    assert on_ray["trials"] == local["trials"] == 4
    assert not seen, f"listening beyond 127.0.0.1 while Ray ran: {seen}"
    assert not ray_processes(), "Ray was left running"


def test_a_rerun_sweep_runs_nothing_that_finished(tmp_path):
    first = sweep_cli(tmp_path)
    assert "0 already in" in first["said"] and "4 to run" in first["said"]
    store = tmp_path / "sweep/results.csv"
    rows = store.read_text().splitlines()
    again = sweep_cli(tmp_path)
    assert "4 already in" in again["said"] and "0 to run" in again["said"]
    assert store.read_text().splitlines() == rows  # not a row more
    # a kill while a row was being written: the torn line is dropped, that trial runs again
    store.write_text("\n".join(rows[:-1]) + "\n" + rows[-1][: len(rows[-1]) // 2])
    mended = sweep_cli(tmp_path)
    assert "3 already in" in mended["said"] and "1 to run" in mended["said"]
    assert table(store) == table_of(rows)
    # the report reads the store alone: neither physics engine is imported for it
    probe = ("import sys; from tools.cli import main; code = main(['experiment', 'report', "
             f"{str(tmp_path / 'sweep')!r}]); "
             "print(code, 'pymunk' in sys.modules, 'mujoco' in sys.modules)")
    said = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)
    assert said.stdout.strip().splitlines()[-1] == "0 False False", said.stdout + said.stderr


def table_of(lines: list[str]) -> dict:
    return {r["key"]: {k: v for k, v in r.items() if k not in ("engine", "wall_s")}
            for r in csv.DictReader(lines)}


def test_a_failing_trial_is_reported_and_the_rest_finish(tmp_path):
    grid = sweep.Grid(controllers=("three-windows",), axes={"spacing": [0.2, 0.3]}, boards=1,
                      time=3.0)
    trials = sweep.grid_trials(grid, str(tmp_path))
    bad = Trial("sweep", "broken", {**trials[0].params, "constants": {"no_such": 1.0}},
                str(tmp_path), 3.0)
    got = []
    results = run_trials([bad, *trials], jobs=1, progress=False, keep_going=True,
                         on_outcome=lambda t, o: got.append((t.key, o.error)))
    assert results[0] is None and all(r is not None for r in results[1:])
    assert got[0][0] == "broken" and "no_such" in got[0][1]
    with pytest.raises(TrialError, match="1 of 3 trials failed: sweep broken: "):
        run_trials([bad, *trials], jobs=2, progress=False)


def test_the_store_keeps_values_exactly_and_refuses_another_sweeps_file(tmp_path):
    path = tmp_path / "results.csv"
    store = ResultStore(path, ["controller", "spacing", "constants"], ["x", "ok", "where"])
    values = {"x": 0.1 + 0.2, "ok": True, "where": [1.5, -2e-17]}
    store.append("a/b,c", {"controller": "three-windows", "spacing": None,
                           "constants": {"K": 5.0}}, values, engine="local", wall_s=1.25)
    store.append("failed", {"controller": "cpg"}, None, engine="ray", wall_s=0.5,
                 error="ValueError: no")
    (row,) = store.done().values()
    assert row["key"] == "a/b,c" and row["metric.x"] == 0.1 + 0.2 and row["metric.ok"] is True
    assert row["metric.where"] == [1.5, -2e-17] and row["param.spacing"] is None
    assert row["param.constants"] == {"K": 5.0} and len(store.rows()) == 2
    with pytest.raises(StoreError, match="another sweep"):
        ResultStore(path, ["controller"], ["x"])


def test_the_grid_is_checked_before_anything_runs(tmp_path):
    grid = tmp_path / "grid.toml"
    grid.write_text('controllers = ["serpenoid"]\n[axes]\nspacing = [0.05]\n')
    done = subprocess.run([*SEA, "experiment", "sweep", "--grid", str(grid), "--out",
                           str(tmp_path)], capture_output=True, text=True)
    assert done.returncode != 0 and "axis spacing" in done.stderr and "0.05" in done.stderr
    assert not (tmp_path / "sweep/results.csv").exists()
    bad = subprocess.run([*SEA, "experiment", "sweep", "--axis", "pegs=1", "--out",
                          str(tmp_path)], capture_output=True, text=True)
    assert bad.returncode != 0 and "unknown axis 'pegs'" in bad.stderr


@pytest.mark.parametrize("engine", ["local", pytest.param("ray", marks=needs_ray)])
def test_ctrl_c_stops_a_sweep_and_leaves_nothing_running(tmp_path, engine):
    """SIGINT to the process group, as a terminal's Ctrl-C: the finished trials stay in the
    store, and neither pool workers nor Ray are left behind."""
    proc = subprocess.Popen([*SEA, "experiment", "sweep", "--axis", "spacing=0.2,0.25,0.3,0.35",
                             "--controllers", "three-windows", "--trials", "2", "--time", "6",
                             "--jobs", "2", "--engine", engine, "--out", str(tmp_path),
                             "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    store = tmp_path / "sweep/results.csv"
    deadline = time.time() + 120
    while time.time() < deadline and not (store.exists()
                                          and len(store.read_text().splitlines()) >= 2):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    assert proc.returncode != 0
    assert "Traceback" not in err or "KeyboardInterrupt" in err
    rows = ResultStore(store, sweep.PARAMS, sweep.METRICS).done()
    assert 1 <= len(rows) < 8
    deadline = time.time() + 10  # the pool's workers end their trials, Ray stops
    while time.time() < deadline and (ray_processes() or alive_in_group(proc.pid)):
        time.sleep(0.2)
    assert not ray_processes(), "Ray was left running"
    assert not alive_in_group(proc.pid), "pool workers left running"


def alive_in_group(group: int) -> list[str]:
    """Processes of a process group that are still running (zombies waiting to be reaped by
    init are done)."""
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                fields = (p / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == group and fields[0] != "Z":
                out.append(p.name)
    return out


def test_tuning_draws_the_same_sets_and_judges_on_boards_the_search_never_saw(tmp_path):
    from tools.experiments import tune
    assert tune.parse_seeds("4000-4002,4007", "--judge-seeds") == [4000, 4001, 4002, 4007]
    with pytest.raises(ValueError, match="each seed once"):
        tune.parse_seeds("1-3,2", "--judge-seeds")
    a, b = tune.candidates("three-windows", 6), tune.candidates("three-windows", 6)
    assert a == b and a[0] == {} and len({json.dumps(d, sort_keys=True) for d in a}) == 6
    for draw in a[1:]:
        for name, (lo, hi, _) in tune.SPACE["three-windows"].items():
            assert lo <= draw[name] <= hi
    plan = tune.search_trials(["cpg", "three-windows"], [1, 2], 6, 10.0, str(tmp_path))
    assert [len(sets) for sets in plan.values()] == [3, 3]  # the same budget: 3 sets x 2 boards
    done = subprocess.run([*SEA, "experiment", "tune", "--train-seeds", "5-6", "--out",
                           str(tmp_path)], capture_output=True, text=True)
    assert done.returncode != 0 and "--judge-seeds: give the boards" in done.stderr
    overlap = subprocess.run([*SEA, "experiment", "tune", "--train-seeds", "5-6",
                              "--judge-seeds", "6-9", "--out", str(tmp_path)],
                             capture_output=True, text=True)
    assert overlap.returncode != 0 and "training boards too: [6]" in overlap.stderr


def test_a_tuned_controller_is_written_where_the_registry_loads_it(tmp_path):
    from controller.registry import from_toml
    from tools.experiments import tune
    best = {"constants": tune.constants("three-windows", {"mass": 0.03, "offset_scale": 0.5,
                                                          "psi": 0.4}), "score": 0.01}
    path = tune.write_toml(tmp_path, "three-windows", best, [1, 2], [3, 4], 8)
    assert from_toml(path).name == "three-windows"
    assert "judged on [3, 4]" in path.read_text()


def test_the_report_pairs_boards_and_tells_backwards_from_forwards():
    """Two boards of one cell: the open loop slides back 0.2 m a cycle, the controller goes
    forward 0.05 m a cycle. Per metre of path the open loop needs fewer cycles (it travels
    further, the wrong way); the progress per cycle says which went in."""
    from tools.experiments.sweep_report import summarise

    def row(controller, seed, rate):
        return {"param.controller": controller, "param.seed": seed, "param.spacing": 0.2,
                "metric.cycles_per_m": 1 / abs(rate), "metric.progress_per_cycle_m": rate,
                "metric.stalled": False,
                "metric.outcome": "through" if rate > 0.065 else "timed out"}
    rows = [row("serpenoid", s, -0.2) for s in (1, 2, 3)] + \
        [row("three-windows", s, 0.05 + 0.01 * s) for s in (1, 2, 3)]
    cell = summarise(rows, {"spacing": [0.2]})["cells"][0]
    tw = cell["controllers"]["three-windows"]
    assert tw["pairs"] == 3 and tw["relative_median"] == pytest.approx(0.2 / 0.07)
    assert tw["progress_difference"] == pytest.approx(0.27) and tw["further_on"] == 3
    assert cell["open_loop_stall_fraction"] == 0.0
    assert tw["through_fraction"] == pytest.approx(2 / 3)  # 0.07 and 0.08 a cycle got through
    assert cell["controllers"]["serpenoid"]["through_fraction"] == 0.0


def test_the_tuning_score_counts_trials_through_and_penalises_the_torque_limit():
    """Through counts first, progress breaks ties, and shaking at the limit loses (the tuned
    single amplitude's lesson, docs/experiments.md)."""
    from tools.experiments import tune

    def rows(outcomes, rate, at_limit):
        return [{"metric.outcome": o, "metric.progress_per_cycle_m": rate,
                 "metric.time_at_torque_limit": at_limit} for o in outcomes]
    shaking = rows(["through", "through"], 0.5, 0.10)
    one = rows(["through", "stalled"], 0.0, 0.0)
    one_faster = rows(["through", "stalled"], 0.3, 0.0)
    assert tune.score(shaking) < tune.score(one) < tune.score(one_faster)
    assert tune.score(one_faster) - tune.score(one) == pytest.approx(0.04 * 0.3)
    assert tune.score(rows(["through"] * 2, 0.0, 0.0)) - tune.score(one) == pytest.approx(0.5)


def test_tune_sets_start_from_the_constants_file():
    from tools.experiments import tune
    tune.BASE = {"nine-windows": {"eta": 1.0}}
    try:
        assert tune.constants("nine-windows", {"mass": 0.1}) == {"eta": 1.0, "mass": 0.1}
        assert tune.constants("nine-windows", {}) == {"eta": 1.0}
        assert tune.constants("cpg", {"coupling": 2.0}) == {"coupling": 2.0}
    finally:
        tune.BASE = {}


def test_a_held_heading_is_a_grid_key_and_a_trial_of_its_own(tmp_path):
    """`heading = 0` in the grid (or --heading): every trial holds it, its key says so (so
    a store keeps it apart from the torque-only trials), and the grid as run says it."""
    grid_file = tmp_path / "grid.toml"
    grid_file.write_text('controllers = ["obstacle-aided"]\nboards = 1\nheading = 0.0\n'
                         '[axes]\nspacing = [0.25]\n')

    class Opts:
        grid = str(grid_file)

    grid = sweep.load_grid(str(grid_file), Opts())
    trials = sweep.grid_trials(grid, str(tmp_path))
    assert [t.key for t in trials] == ["obstacle-aided+heading0/spacing=0.25/seed3000"]
    assert trials[0].params["heading"] == 0.0 and "heading = 0.0" in sweep.grid_toml(grid)
    plain = sweep.Grid(controllers=("obstacle-aided",), axes={"spacing": [0.25]}, boards=1)
    assert sweep.grid_trials(plain, str(tmp_path))[0].key == "obstacle-aided/spacing=0.25/seed3000"
