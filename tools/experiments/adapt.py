"""adapt: a nominal shape that adapts (issue 18; the paper's future work) against the same
controller without it, on Fig. 10's boards.

Each controller of CONTROLLERS runs as fig10 runs it (its friction offset, 120 s on
`pegs:1100+i`, the same ends), once as it is and once with `controller.steering.Adapt`: A0
follows the running mean of sigma_d's amplitudes with time constant TAU, within [LOW, HIGH].
Reported per board: progress per wave cycle (sim.world.progress: forward, whole periods), the
final A0, and the paired difference with its two-sided permutation p (docs/experiments.md's
statistics).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .fig10 import RAMP, SEED, TRIAL_TIME as TIME, _ended, load_offsets, trial_metrics
from .trial import Trial
from .session import daemon_run
from .stats import mean_sd, paired_permutation

CONTROLLERS = ("nine-windows", "three-windows")
TAU, LOW, HIGH = 30.0, 0.5, 1.5


def trials(opts) -> list[Trial]:
    seed = SEED if opts.seed is None else opts.seed
    return [Trial("adapt", f"{c}{'+adapt' * a}/seed{s}", {"controller": c, "adapt": a,
                                                           "seed": s, "time": opts.time or TIME},
                  str(opts.out), seconds=opts.time or TIME)
            for s in range(seed, seed + (opts.trials or 10)) for c in CONTROLLERS
            for a in (False, True)]


def run(trial: Trial) -> dict:
    from controller.steering import Adapt, SteeredController
    p = trial.params
    c, seed = p["controller"], p["seed"]
    offsets = load_offsets()
    constants = {"friction_offset": offsets[c]} if c in offsets else {}
    log = Path(trial.out) / "logs" / f"{c}{'-adapt' * p['adapt']}-seed{seed}.mcap"
    made = []

    def wrap(ctl):
        made.append(SteeredController(ctl, adapt=Adapt(TAU, LOW, HIGH)))
        return made[-1]
    s = daemon_run(c, constants, f"pegs:{seed}", p["time"] - RAMP, log, ramp=RAMP,
                   until=_ended, wrap=wrap if p["adapt"] else None)
    a0 = made[0].steering.values["amplitude"] if made else None
    return {"controller": c, "adapt": p["adapt"], "seed": seed, **trial_metrics(s, log),
            "final_amplitude": a0, "log": str(log)}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    table, pairs = {}, []
    for c in CONTROLLERS:
        rows = {a: sorted((r for r in results if r["controller"] == c and r["adapt"] == a),
                          key=lambda r: r["seed"]) for a in (False, True)}
        rate = {a: [r["progress_per_cycle_m"] if r["progress_per_cycle_m"] is not None
                    else float("nan") for r in rows[a]] for a in rows}
        for a in (False, True):
            mean, sd = mean_sd(rate[a])
            table[f"{c}{'+adapt' * a}"] = {
                "progress_per_cycle_mean": mean, "progress_per_cycle_sd": sd,
                "progress_per_cycle": rate[a], "n": len(rows[a]),
                "outcomes": [r["outcome"] for r in rows[a]],
                "final_amplitude": [r["final_amplitude"] for r in rows[a]],
                "time_at_torque_limit": float(np.mean([r["time_at_torque_limit"]
                                                       for r in rows[a]]))}
        diff, p = paired_permutation(rate[True], rate[False])
        wins = sum(x > y for x, y in zip(rate[True], rate[False]))
        pairs.append({"pair": f"{c}+adapt - {c}", "mean_difference": diff,
                      "p_two_sided": p, "wins": wins, "pairs": len(rate[True])})
    doc = {"experiment": "adapt", "adapt": {"tau_s": TAU, "low": LOW, "high": HIGH},
           "table": table, "comparisons": pairs, "trials": results,
           "files": [str(out / "adapt.json")]}
    (out / "adapt.json").write_text(json.dumps(doc, indent=2) + "\n")
    return doc
