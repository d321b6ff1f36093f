"""`sea experiment sweep`, `report` and `tune` (tools/experiments/sweep.py, sweep_report.py,
tune.py): what the store lacks is run, each row stored as its trial finishes, and the report is
made from the store alone."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from ..experiments.runner import run_trials


def _modules():
    """The sweep's modules, imported when a command needs them: they need the [sim] extra,
    which `sea` on the core alone does not have."""
    from ..experiments import sweep, sweep_report, tune
    return sweep, sweep_report, tune


def sweep(args: argparse.Namespace) -> int:
    """Run what the store does not hold yet, then report from the store."""
    grid_module, sweep_report, _ = _modules()
    out = Path(args.out)
    grid = grid_module.load_grid(args.grid, args)
    trials = grid_module.grid_trials(grid, str(out))
    store = grid_module.results(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "grid.toml").write_text(grid_module.grid_toml(grid))
    failed = _run_missing(trials, store, args, f"({len(grid.cells())} cells x {grid.boards} "
                          f"boards x {len(grid.controllers)} controllers)")
    report = sweep_report.report(out)
    report["failed"] = failed
    if args.json:
        print(json.dumps(report))
    else:
        _print_sweep(report)
    return 1 if failed else 0


def _run_missing(trials: list, store, args: argparse.Namespace, what: str = "") -> list[str]:
    """Run the trials the store does not hold (with these parameters), each row stored as it
    finishes; the keys of those that failed."""
    done = store.done()
    todo = [t for t in trials if not _same(done.get(t.key), t.params)]
    if getattr(args, "keep_logs", False):
        todo = [replace(t, params={**t.params, "keep_logs": True}) for t in todo]
    print(f"sea experiment {args.name}: {len(trials)} trials{' ' + what if what else ''}; "
          f"{len(trials) - len(todo)} already in {store.path}, {len(todo)} to run on "
          f"{args.engine}", flush=True)
    failed = []

    def stored(trial, outcome) -> None:
        store.append(trial.key, trial.params, outcome.result, engine=args.engine,
                     wall_s=round(outcome.wall_s, 3), error=outcome.error)
        if outcome.error is not None:
            failed.append(trial.key)

    run_trials(todo, jobs=args.jobs, progress=not args.no_progress, engine=args.engine,
               ray_address=args.ray_address, on_outcome=stored, keep_going=True)
    return failed


def tune(args: argparse.Namespace) -> int:
    grid_module, _, tuning = _modules()
    out = Path(args.out)
    names = ([n.strip() for n in args.controllers.split(",")] if args.controllers
             else tuning.TUNED)
    controllers = tuning.check_controllers(names)
    train = tuning.parse_seeds(args.train_seeds or "3100-3103", "--train-seeds")
    judge = tuning.parse_seeds(args.judge_seeds, "--judge-seeds")
    if set(train) & set(judge):
        raise ValueError(f"--judge-seeds must be boards the search never sees; these are "
                         f"training boards too: {sorted(set(train) & set(judge))}")
    time, budget = args.time or tuning.DEFAULT_TIME, args.budget or 32
    if budget < len(train):
        raise ValueError(f"--budget {budget} is less than one set of constants on the "
                         f"{len(train)} training boards")
    from tools.experiments.constants import constants_of
    tuning.BASE = constants_of(args)  # --constants: each controller's sets start from it
    store = grid_module.results(out)
    plan = tuning.search_trials(controllers, train, budget, time, str(out))
    search = [t for sets in plan.values() for _, trials in sets for t in trials]
    failed = _run_missing(search, store, args, f"of search ({budget // len(train)} sets x "
                          f"{len(train)} boards x {len(controllers)} controllers)")
    tuned = tuning.best(plan, store.done())
    files = [str(tuning.write_toml(out / "tuned", c, r, train, judge, budget))
             for c, r in tuned.items()]
    trials = tuning.judge_trials(tuned, judge, time, str(out))
    failed += _run_missing(trials, store, args, "of judging")
    table = tuning.judged(store.done(), tuned, judge, time, str(out))
    report = tuning.report_json(out, train_seeds=train, judge_seeds=judge, budget=budget,
                              search_seed=tuning.SEARCH_SEED, time_s=time, tuned=tuned,
                              judged=table, failed=failed, files=files)
    if args.json:
        print(json.dumps(report))
        return 1 if failed else 0
    print(f"judged on boards {judge[0]}..{judge[-1]} ({len(judge)}), tuned on {train}, "
          f"{budget} trials each:")
    for c, row in table.items():
        line = (f"  {c:17s} through {row['through']}/{row['n']}, progress "
                f"{100 * row['mean']:+6.2f} +- {100 * row['sd']:5.2f} "
                f"cm/cycle, at the torque limit {row['at_torque_limit']:.0%} of the time")
        if "over_open_loop" in row:
            line += (f"; over open loop {100 * row['over_open_loop']:+.2f} (p = "
                     f"{row['p_open_loop']:.3f}, {row['wins']}/{row['n']} boards); defaults "
                     f"{100 * row['default_mean']:+.2f}")
        print(line)
    for f in files + [str(out / "report.json")]:
        print(f"  {f}")
    return 1 if failed else 0


def _same(row: dict | None, params: dict) -> bool:
    """Whether a stored row is the run of a trial with these parameters."""
    return row is not None and all(row[f"param.{k}"] == params.get(k)
                                   for k in params if k != "keep_logs")


def report(args: argparse.Namespace) -> int:
    """A sweep's tables and figures from its store alone: no simulator imported."""
    from ..experiments import sweep_report
    if not args.folder:
        raise ValueError("report: give the sweep's folder, as in `sea experiment report "
                         "results/sweep`")
    report = sweep_report.report(args.folder)
    if args.json:
        print(json.dumps(report))
    else:
        _print_sweep(report)
    return 0


def _print_sweep(report: dict) -> None:
    print(f"sea experiment sweep: {report['trials']} trials in the store")
    for e in report["cells"]:
        cell = ", ".join(f"{k} {v:g}" for k, v in e["cell"].items()) or "defaults"
        stall = e["open_loop_stall_fraction"]
        print(f"  {cell}: open loop stalled in "
              + ("-" if stall is None else f"{stall:.0%}") + f" of {e['open_loop_trials']}")
        for c, st in e["controllers"].items():
            parts = []
            if "progress_difference" in st:  # the measure to read: which way it went
                parts.append(f"progress {100 * st['progress_difference']:+.1f} cm/cycle on the "
                             f"open loop's (further on {st['further_on']} boards, p = "
                             f"{st['progress_p']:.3f})")
            if "relative_median" in st:  # counts a slide back as travel
                parts.append(f"cycles/m x{st['relative_median']:.2f} (p = "
                             f"{st['p_two_sided']:.3f})")
            if parts:
                print(f"    {c:17s} " + "; ".join(parts))
    for f in report.get("failed", []):
        print(f"  FAILED {f}")
    for f in report.get("files", []):
        print(f"  {f}")
