"""`sea experiment NAME`: the paper's experiments in simulation (tools/experiments,
docs/experiments.md).

    sea experiment fig2                       # Fig. 2: whole-body amplitude compliance
    sea experiment fig5                       # Fig. 5: three activation windows
    sea experiment calibrate --write          # section VI's friction offset, for fig10
    sea experiment fig10 --jobs 2             # Fig. 10: open loop + 6 controllers x 5 boards
    sea experiment fig10 --trials 1 --time 10 # a short variant
    sea experiment fig6                       # Fig. 6: torsional compliance over a rock's edge
    sea experiment fig7 --jobs 2              # Fig. 7: torsional windows over rock piles
    sea experiment fig9 --jobs 2              # Fig. 9: the hexapod on a rising platform
    sea experiment sweep --grid grid.toml --jobs 2   # a grid over boards and controllers
    sea experiment sweep --axis spacing=0.15,0.25 --controllers serpenoid,three-windows
    sea experiment report results/sweep       # a sweep's tables and figures, from its store
    sea experiment tune --judge-seeds 4000-4009 --jobs 2   # tune six controllers, judge them
    sea experiment fig10 --engine ray --jobs 8   # the trials as Ray tasks (the [cluster] extra)

Every run is the daemon driving an embedded simulated robot over CAN in lockstep. Each writes
its MCAP logs, a results file (JSON and CSV) and a PNG figure under --out, and shows its
progress in simulated seconds on a terminal.

A sweep (tools/experiments/sweep.py) writes one row per trial to DIR/results.csv as each
finishes; run again, it skips the trials already there, so a killed sweep resumes.

Exit code: 0 when every check the experiment makes holds (fig10, fig6, fig7, calibrate and
sweep report findings and make none; a sweep exits 1 if a trial failed), 1 when one fails.
fig5 exits 1 today: 5 of its 7 checks pass, and the two that fail are where the simulation and
the paper part (docs/experiments.md).
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

from ..experiments import EXPERIMENTS
from ..experiments import physics
from ..experiments.physics import PHYSICS
from ..experiments.runner import run_trials
from . import sweeps


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("experiment", help="reproduce the paper's experiments in simulation",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", help=f"one of {', '.join(EXPERIMENTS)}, sweep, report, tune")
    p.add_argument("folder", nargs="?", help="report: the sweep's folder (results/sweep)")
    p.add_argument("--trials", type=int, help="fig10: peg boards per controller (5); fig7: rock "
                                               "piles (5)")
    p.add_argument("--seed", type=int, help="fig10: the first board's seed (1100); fig7: the "
                                            "first pile's (2000)")
    p.add_argument("--time", type=float, help="fig10: the longest trial, s (120); fig7: 60; "
                                              "fig6: 10; fig9: 12")
    p.add_argument("--controllers", help="fig10: comma-separated names instead of the open-loop "
                                         "serpenoid and the paper's six (e.g. serpenoid,cpg); "
                                         "fig7: instead of its three runs (torsional-windows, "
                                         "torsional-held, serpenoid, or any snake controller)")
    p.add_argument("--constants", metavar="FILE.toml",
                   help="fig10, fig7, tune: constants per controller, a table each ([serpenoid] "
                        "eta = 1.0), over the registry's defaults and the calibrated friction "
                        "offset (tune: under every set it draws)")
    _world_options(p)
    p.add_argument("--cycles", type=int, help="calibrate: whole cycles measured (8)")
    p.add_argument("--write", action="store_true",
                   help="calibrate: write tools/experiments/friction_offsets.json")
    p.add_argument("--grid", metavar="FILE.toml", help="sweep: the grid (see sweep.py's doc)")
    p.add_argument("--axis", action="append", metavar="NAME=V1,V2",
                   help="sweep: an axis of the grid, repeatable (spacing, peg_radius, "
                        "peg_friction, ground_friction)")
    p.add_argument("--budget", type=int, help="tune: trials per controller (32)")
    p.add_argument("--train-seeds", help="tune: the boards the search runs on (3100-3103)")
    p.add_argument("--judge-seeds", help="tune: the boards the tuned constants are judged on, "
                                         "never seen by the search (no default: say which)")
    p.add_argument("--keep-logs", action="store_true",
                   help="sweep: keep every trial's MCAP log under logs/ (off: a log per "
                        "trial is a few MB)")
    p.add_argument("--jobs", type=int, default=1,
                   help="worker processes, or Ray CPUs (1: in this process)")
    p.add_argument("--engine", choices=("local", "ray"), default="local",
                   help="where the trials run: a local process pool, or Ray tasks")
    p.add_argument("--ray-address", metavar="ADDR",
                   help="with --engine ray: an existing cluster (default: a Ray instance of "
                        "this command's own, on 127.0.0.1 only)")
    p.add_argument("--out", default="results", help="folder for logs, results and figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def _world_options(p: argparse.ArgumentParser) -> None:
    """The world's physics, the IMU frames and the held heading: the options a trial's run
    takes beyond its controller and its board."""
    p.add_argument("--physics", choices=PHYSICS,
                   help="fig10, sweep, goal: the peg boards in the planar engine (pymunk, the "
                        "default) or their 3-D twins (MuJoCo: pegs3d:SEED, the same pegs); "
                        "results go to NAME-3d/")
    p.add_argument("--contact-time", type=float, metavar="S",
                   help="with --physics mujoco: the contacts' solref time constant (MuJoCo's "
                        "default 0.02 s; smaller is harder, the physics step at most half of "
                        "it)")
    p.add_argument("--floor-drag", type=float, metavar="C",
                   help="fig10, planar: viscous drag added to the floor's Coulomb friction, "
                        "N s/m a module (the Coulomb-plus-viscous sleeve law, issue 31)")
    p.add_argument("--floor-friction", type=float,
                   help="fig2, fig5: the floor's Coulomb coefficient (0.05; the peg board's is 0.25)")
    p.add_argument("--imu-divider", type=int, metavar="N", help="fig10: IMU frames every N "
                   "SYNCs (0 off; default: on only for controllers that read them)")
    p.add_argument("--heading", type=float, metavar="DEG",
                   help="fig10, fig7, sweep: every controller with a held heading, DEG from the one "
                        "the snake starts in (docs/controller.md, \"The held heading\")")


# the physics each experiment runs on (the [sim] extra); every one draws with matplotlib
ENGINES = {"fig6": ("mujoco",), "fig7": ("mujoco",), "fig9": ("mujoco",),
           "imu": ("pymunk", "mujoco")}

ONLY = {"trials": ("fig10", "fig7", "sweep", "goal", "adapt", "imu"),
        "seed": ("fig10", "fig7", "sweep", "goal", "adapt"),
        "time": ("fig10", "fig9", "fig6", "fig7", "sweep", "goal", "adapt", "imu"),
        "controllers": ("fig10", "sweep", "fig7"), "floor_friction": ("fig2", "fig5"),
        "constants": ("fig10", "fig7", "tune"),
        "physics": ("fig10", "sweep", "goal"), "contact_time": ("fig10", "sweep", "goal"),
        "floor_drag": ("fig10",), "imu_divider": ("fig10",), "heading": ("fig10", "fig7", "sweep"),
        "cycles": ("calibrate",), "write": ("calibrate",), "grid": ("sweep",),
        "axis": ("sweep",), "keep_logs": ("sweep", "tune"), "folder": ("report",),
        "budget": ("tune",), "train_seeds": ("tune",), "judge_seeds": ("tune",)}
ONLY["controllers"] += ("tune",)
ONLY["time"] += ("tune",)
NAMES = EXPERIMENTS + ("sweep", "report", "tune")


def run(args: argparse.Namespace) -> int:
    if args.name not in NAMES:
        raise ValueError(f"unknown experiment {args.name!r}; valid: {', '.join(NAMES)}")
    for option, owners in ONLY.items():
        if getattr(args, option) not in (None, False) and args.name not in owners:
            raise ValueError(f"--{option.replace('_', '-')} is for {' and '.join(owners)}, "
                             f"not {args.name}")
    if args.floor_friction is not None and not args.floor_friction >= 0:
        raise ValueError(f"--floor-friction must be 0 or more, not {args.floor_friction:g}")
    for option in ("trials", "cycles", "jobs"):
        value = getattr(args, option)
        if value is not None and value < 1:
            raise ValueError(f"--{option} must be at least 1, not {value}")
    if args.time is not None and not args.time > 2.0:
        raise ValueError(f"--time must be longer than the 2 s ramp-in, not {args.time:g}")
    if args.name == "report":
        return sweeps.report(args)
    needs = ("mujoco",) if args.physics == "mujoco" else ENGINES.get(args.name, ("pymunk",))
    for engine in needs + ("matplotlib",):
        importlib.import_module(engine)  # an extra missing: one line now, not in each trial
    suffix = physics.folder_suffix(physics.of(args), physics.contact_time_of(args),
                                   physics.floor_drag_of(args))
    args.out = str(Path(args.out).resolve() / (args.name + suffix))
    if args.name == "sweep":
        return sweeps.sweep(args)
    if args.name == "tune":
        return sweeps.tune(args)
    module = importlib.import_module(f"tools.experiments.{args.name}")
    if args.name == "fig10":
        module.load_offsets()  # fail before any trial runs
    trials = module.trials(args)
    results = run_trials(trials, jobs=args.jobs, progress=not args.no_progress,
                         engine=args.engine, ray_address=args.ray_address)
    report = module.report(trials, results, args)
    if args.json:
        print(json.dumps(report))
    else:
        _print(report)
    return 1 if report.get("passed") is False else 0


def _number(x: float | None) -> str:
    return "-" if x is None else f"{x:.1f}"


def _print(report: dict) -> None:
    name = report["experiment"]
    print(f"sea experiment {name}:")
    for c in report.get("checks", []):
        print(f"  {'PASS' if c['passed'] else 'FAIL'}  {c['check']}: {c['measured']}")
    if name == "fig10":
        for c, row in report["table"].items():
            ends = ", ".join(f"{n} {o}" for o, n in row["outcomes"].items() if n)
            print(f"  {c:17s} progress {100 * row['progress_per_cycle_mean']:+6.2f} +- "
                  f"{100 * row['progress_per_cycle_sd']:5.2f} cm/cycle, cycles/m median "
                  f"{_number(row['cycles_per_m_median'])}; {ends}")
        for claim, rows in report["claims"].items():
            for r in rows:
                print(f"  {claim}: {r['better']} > {r['worse']}: "
                      f"{100 * r['mean_difference']:+.2f} cm/cycle, {r['wins']}/{r['pairs']} "
                      f"boards, p = {r['p_two_sided']:.3f} ("
                      f"{'the paper' if r['papers_direction'] else 'not the paper'}'s direction)")
    if name == "fig6":
        for k, row in report["settled"].items():
            phis = {n: v for n, v in row["settled_sigma"].items() if n.startswith("phi")}
            print(f"  {k:10s} modules on the rock {row['modules_on_the_rock']:.1f}, touching "
                  f"anything {row['modules_touching']:.1f}; settled "
                  + ", ".join(f"{n} {v:+.3f}" for n, v in phis.items()))
    if name == "fig7":
        for c, row in report["table"].items():
            print(f"  {c:18s} progress {row['progress_mean']:+.3f} +- {row['progress_sd']:.3f} m, "
                  f"over the pile {row['over']}/{row['n']}, "
                  f"stalled {row['stuck']}/{row['n']}, cycles/m median "
                  f"{_number(row['cycles_per_m_median'])}")
        for r in report["comparisons"]:
            print(f"  {r['pair']}: {r['progress_difference_m']:+.3f} m, p = {r['p_two_sided']:.3f}")
    if name == "goal":
        for c, row in report["table"].items():
            t = row["time_to_goal_median_s"]
            to = row["path_to_goal_median_m"]
            print(f"  {c:21s} reached {row['reached']}/{row['boards']}, time to goal median "
                  f"{'-' if t is None else f'{t:.1f} s'}, path to it median "
                  f"{'-' if to is None else f'{to:.2f} m'}, closest median "
                  f"{row['closest_median_m']:.2f} m")
    if name == "adapt":
        for c, row in report["table"].items():
            print(f"  {c:20s} progress {100 * row['progress_per_cycle_mean']:+6.2f} +- "
                  f"{100 * row['progress_per_cycle_sd']:5.2f} cm/cycle")
        for r in report["comparisons"]:
            print(f"  {r['pair']}: {100 * r['mean_difference']:+.2f} cm/cycle, {r['wins']}/"
                  f"{r['pairs']} boards, p = {r['p_two_sided']:.3f}")
    module = importlib.import_module(f"tools.experiments.{name}")
    for line in getattr(module, "lines", lambda report: [])(report):  # its own table's lines
        print(f"  {line}")
    if name == "fig9":
        for k, v in report["settled_roll_deg"].items():
            print(f"  {k:8s} settled roll {v:.2f} degrees")
    for f in report.get("files", []):
        print(f"  {f}")
