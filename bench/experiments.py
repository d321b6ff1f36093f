"""Benchmark of `sea experiment fig10` (issue 6): the full default comparison on this machine.

    python bench/experiments.py [--jobs 2] [--trials 5] [--time 120] [--json]

1. Baseline, same invocation: one trial (three-windows on the first board, the whole trial
   time) run alone in this process, with nothing else running: its real-time factor
   (simulated s per wall s) is what one core gives one trial.
2. The full experiment: the open-loop serpenoid and the paper's 6 controllers x `--trials`
   boards, plus each controller's run on the free floor, on a pool of `--jobs` processes, as
   `sea experiment fig10 --jobs J` runs it (logs, results and figure included). Reported:
   wall time (target: under 5 minutes with --jobs 2), simulated seconds, the aggregate
   real-time factor, and that factor over the baseline's (the pool's speed-up; 2 is perfect on
   2 cores).
3. The bare engine, same invocation: Chipmunk's ten 1 ms steps a period on the first board's
   world with nothing around them. The experiment's wall time over what the bare engine would
   take for the same simulated seconds on `--jobs` cores is the stack's cost (issue 15: the
   target of 90 s for the default run).
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from tools.cli import build_parser
from tools.experiments import fig10
from tools.experiments.runner import run_trials
from tools.experiments.trial import run_one


def bare_engine_period_us(seed: int, periods: int = 2000) -> float:
    """Chipmunk alone on board `seed`'s world: wall time per 10 ms period, motors frozen."""
    from sim.physics.planar import PlanarBackend, random_board
    space = PlanarBackend(random_board(seed)).world.space
    t0 = time.perf_counter()
    for _ in range(periods * 10):
        space.step(0.001)
    return (time.perf_counter() - t0) / periods * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--time", type=float, default=fig10.TRIAL_TIME)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        opts = build_parser().parse_args(["experiment", "fig10", "--trials", str(args.trials),
                                          "--time", str(args.time), "--out", tmp])
        opts.out = str(Path(tmp) / "fig10")
        trials = fig10.trials(opts)
        one = next(t for t in trials if t.params["controller"] == "three-windows")
        t0 = time.perf_counter()
        base = run_one(one)
        base_wall = time.perf_counter() - t0
        base_rtf = base["time_s"] / base_wall
        t0 = time.perf_counter()
        results = run_trials(trials, jobs=args.jobs, progress=False)
        fig10.report(trials, results, opts)
        wall = time.perf_counter() - t0
    simulated = sum(r["time_s"] for r in results)
    out = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                      f"{platform.machine()}", "jobs": args.jobs, "trials": len(trials),
           "baseline": {"trial": one.key, "simulated_s": base["time_s"], "wall_s": base_wall,
                        "rtf": base_rtf},
           "experiment": {"wall_s": wall, "simulated_s": simulated, "rtf": simulated / wall,
                          "speedup_over_baseline": simulated / wall / base_rtf,
                          "outcomes": {o: sum(r["outcome"] == o for r in results)
                                       for o in fig10.OUTCOMES}},
           "target_wall_s": 90.0}
    floor = bare_engine_period_us(fig10.SEED)
    floor_wall = simulated / 0.01 * floor * 1e-6 / args.jobs
    out["bare_engine"] = {"period_us": floor, "wall_s_for_the_same_simulation": floor_wall,
                          "experiment_over_bare_engine": wall / floor_wall}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    b, e = out["baseline"], out["experiment"]
    print(f"fig10, {len(trials)} trials of up to {args.time:g} s, --jobs {args.jobs} "
          f"({out['machine']})")
    print(f"  baseline, one trial alone ({b['trial']}): {b['simulated_s']:.1f} s simulated in "
          f"{b['wall_s']:.1f} s wall, x{b['rtf']:.1f} real time")
    print(f"  experiment: {e['wall_s']:.0f} s wall for {e['simulated_s']:.0f} s simulated "
          f"(outcomes {e['outcomes']}): x{e['rtf']:.1f} real time, "
          f"x{e['speedup_over_baseline']:.2f} the baseline's")
    f = out["bare_engine"]
    floor_wall = f["wall_s_for_the_same_simulation"]
    print(f"  bare engine: {f['period_us']:.0f} us per period, so {floor_wall:.0f} s on "
          f"{args.jobs} cores for the same simulation; the experiment takes "
          f"x{f['experiment_over_bare_engine']:.1f} that")
    print(f"  target: under {out['target_wall_s']:.0f} s wall")


if __name__ == "__main__":
    main()
