"""tune: each controller's constants searched on training boards with the same budget of
trials, then judged on boards the search never saw (`sea experiment tune`).

    sea experiment tune --judge-seeds 4000-4009 [--train-seeds 3100-3103] [--budget 32]
                        [--controllers cpg,three-windows] [--time 22] [--jobs 2]

1. **Search** (plain random search, on the same engine as every other trial): for each
   controller, `budget / len(train seeds)` sets of constants, the first its defaults, the rest
   drawn from SPACE (log-uniform for scales, uniform otherwise) with a fixed generator, so a
   rerun draws the same sets; each set runs on every training board. Ray Tune would add a
   scheduler built for long training runs with early stopping; these trials are short,
   independent and equal, and a fixed random budget is what "the same budget for every
   controller" means most plainly. A set's score (`score`) is the share of its training
   trials that got through the pegs, then its mean progress per cycle (fig10's paired metric)
   as a tie-break worth less than one trial more through; a set whose trials spent over 5 %
   of their control cycles with some module at its torque limit scores 1 less, so that
   shaking through the pegs does not win (docs/experiments.md, "A tuned comparison"). With
   `--constants FILE.toml`, every set of a controller (its defaults too) starts from that
   file's table for it, e.g. the wavelength.
2. **Judging**: the best set of each controller, its defaults and the open-loop serpenoid on
   the judging seeds, which only the command line gives (there is no default that the search
   could see), and which must not overlap the training seeds.

The tuned constants go to OUT/tuned/NAME.toml, which `sea control --controller FILE` and the
registry's `from_toml` load; report.json records both seed lists, the budget and every score.
Both phases keep their rows in OUT/results.csv (store.py), so a rerun resumes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from controller.registry import describe

from .calibrate import load_offsets
from .fig10 import REFERENCE
from .trial import Trial
from .stats import mean_sd, paired_permutation
from .sweep import AXES, TIME, trial_key

TUNED = ("cpg", "cpg-force", "single-amplitude", "three-windows", "six-windows", "nine-windows")
SEARCH_SEED = 0
DEFAULT_TIME = TIME  # s per trial, the sweep's
# constant: (low, high, log scale); "offset_scale" multiplies the calibrated friction offset
DMP = {"mass": (0.01, 0.25, True), "stiffness": (1.0, 25.0, True),
       "damping_ratio": (0.5, 2.0, False), "offset_scale": (0.0, 2.0, False)}
SPACE = {
    "cpg": {"coupling": (0.5, 8.0, True)},
    "cpg-force": {"coupling": (0.5, 8.0, True), **DMP},
    "single-amplitude": DMP,
    "three-windows": {**DMP, "psi": (0.25, 1.0, False)},
    "six-windows": {**DMP, "psi": (0.25, 1.0, False)},
    "nine-windows": {**DMP, "psi": (0.25, 1.0, False)},
}


def parse_seeds(text: str | None, option: str) -> list[int]:
    """"4000-4009" or "4000,4003,4007" (or a mix) as a list of seeds."""
    if not text:
        raise ValueError(f"{option}: give the boards' seeds, as 4000-4009 or 4000,4002")
    seeds: list[int] = []
    try:
        for part in text.split(","):
            a, dash, b = part.strip().partition("-")
            seeds += list(range(int(a), int(b) + 1)) if dash else [int(a)]
    except ValueError:
        raise ValueError(f"{option} {text!r}: expected seeds as 4000-4009 or 4000,4002") from None
    if len(set(seeds)) != len(seeds) or not seeds:
        raise ValueError(f"{option} {text!r}: each seed once")
    return seeds


def candidates(controller: str, count: int, seed: int = SEARCH_SEED) -> list[dict]:
    """`count` sets of constants for `controller`: {} (its defaults) first, then draws."""
    space = SPACE[controller]
    rng = np.random.default_rng([seed, sorted(SPACE).index(controller)])
    out: list[dict] = [{}]
    while len(out) < count:
        draw = {}
        for name, (lo, hi, log) in space.items():
            u = rng.uniform(math.log(lo), math.log(hi)) if log else rng.uniform(lo, hi)
            draw[name] = round(math.exp(u) if log else u, 4)
        out.append(draw)
    return out


AT_LIMIT_MAX = 0.05  # a set whose trials spend more of their time at the torque limit loses 1
TIE_BREAK = 0.04  # the weight of progress per cycle (m, within +-1): under one trial in 20

BASE: dict[str, dict] = {}  # --constants: every set of a controller starts from its table


def constants(controller: str, draw: dict) -> dict:
    """A draw as the registry's constants, over BASE's table for the controller: the offset
    scale applied to the calibrated offset."""
    out = dict(BASE.get(controller, {}))
    out.update({k: v for k, v in draw.items() if k != "offset_scale"})
    if "offset_scale" in draw:
        out["friction_offset"] = round(load_offsets()[controller] * draw["offset_scale"], 6)
    return out


def _trial(controller: str, consts: dict, seed: int, time: float, out: str) -> Trial:
    params = {"controller": controller, "seed": seed, "time": time,
              **dict.fromkeys(AXES), "constants": consts}
    return Trial("sweep", trial_key(params), params, out, seconds=time)


def search_trials(controllers, train: list[int], budget: int, time: float, out: str):
    """{controller: [(draw, [trials on each training board])]}."""
    count = max(1, budget // len(train))
    return {c: [(d, [_trial(c, constants(c, d), s, time, out) for s in train])
                for d in candidates(c, count)] for c in controllers}


def score(rows: list[dict]) -> float:
    """A set's training score: the share of its trials through the pegs, plus TIE_BREAK times
    its mean progress per cycle (m, clipped to +-1; no whole cycle: 0), less 1 if its trials
    spent over AT_LIMIT_MAX of their control cycles at the torque limit."""
    through = np.mean([r["metric.outcome"] == "through" for r in rows])
    rate = np.mean([r["metric.progress_per_cycle_m"] or 0.0 for r in rows])
    at_limit = np.mean([r["metric.time_at_torque_limit"] or 0.0 for r in rows])
    return float(through + TIE_BREAK * np.clip(rate, -1.0, 1.0)
                 - (1.0 if at_limit > AT_LIMIT_MAX else 0.0))


def best(plan: dict, done: dict) -> dict:
    """{controller: {"draw", "constants", "score", "scores"}} from the finished rows."""
    out = {}
    for c, sets in plan.items():
        scored = []
        for draw, trials in sets:
            rows = [done[t.key] for t in trials if t.key in done]
            if len(rows) == len(trials):
                scored.append((score(rows), draw, trials[0].params["constants"]))
        if not scored:
            raise ValueError(f"tune: no set of {c}'s constants finished on every training board")
        top = max(scored, key=lambda s: s[0])  # the first of equals: the defaults win ties
        out[c] = {"draw": top[1], "constants": top[2], "score": top[0],
                  "scores": [{"draw": d, "score": s} for s, d, _ in scored]}
    return out


def judge_trials(tuned: dict, judge: list[int], time: float, out: str) -> list[Trial]:
    """The tuned sets, the defaults and the open loop on the judging boards."""
    trials = [_trial(REFERENCE, constants(REFERENCE, {}), s, time, out) for s in judge]
    for c, t in tuned.items():
        trials += [_trial(c, t["constants"], s, time, out) for s in judge]
        if t["constants"] != constants(c, {}):
            trials += [_trial(c, constants(c, {}), s, time, out) for s in judge]
    return trials


def write_toml(folder: Path, controller: str, result: dict, train, judge, budget) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    lines = [f"# {controller} tuned by `sea experiment tune`: random search, {budget} trials on "
             f"training boards {train}; judged on {judge}",
             f"# training score (share through, progress per cycle as a tie-break, torque "
             f"limit penalised; tune.score): {result['score']:.5f}",
             f'controller = "{controller}"']
    lines += [f"{k} = {float(v)!r}" for k, v in sorted(result["constants"].items())]
    path = folder / f"{controller}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def judged(rows: dict, tuned: dict, judge: list[int], time: float, out: str) -> dict:
    """Per controller on the judging boards: tuned and default progress per cycle, and the
    paired tests against the open loop and against the defaults."""
    def series(c, consts, metric="progress_per_cycle_m"):
        keys = [_trial(c, consts, s, time, out).key for s in judge]
        return [rows[k][f"metric.{metric}"] or 0.0 for k in keys if k in rows]

    def at_limit(c, consts):  # the share of control cycles with a module at its torque limit
        return float(np.mean(series(c, consts, "time_at_torque_limit") or [0.0]))

    def through(c, consts):  # how many of the judging boards it got through
        keys = [_trial(c, consts, s, time, out).key for s in judge]
        return sum(rows[k]["metric.outcome"] == "through" for k in keys if k in rows)

    base = constants(REFERENCE, {})
    ref = series(REFERENCE, base)
    table = {REFERENCE: {"mean": mean_sd(ref)[0], "sd": mean_sd(ref)[1], "n": len(ref),
                         "at_torque_limit": at_limit(REFERENCE, base),
                         "through": through(REFERENCE, base)}}
    for c, t in tuned.items():
        plain = constants(c, {})
        mine, default = series(c, t["constants"]), series(c, plain)
        row = {"mean": mean_sd(mine)[0], "sd": mean_sd(mine)[1], "n": len(mine),
               "default_mean": mean_sd(default)[0], "constants": t["constants"],
               "at_torque_limit": at_limit(c, t["constants"]),
               "default_at_torque_limit": at_limit(c, plain),
               "through": through(c, t["constants"]), "default_through": through(c, plain)}
        if len(mine) == len(ref):
            d, p = paired_permutation(mine, ref)
            row.update(over_open_loop=d, p_open_loop=p, wins=int(sum(
                a > b for a, b in zip(mine, ref))))
        if len(mine) == len(default):
            d, p = paired_permutation(mine, default)
            row.update(over_default=d, p_default=p)
        table[c] = row
    return table


def check_controllers(names) -> tuple[str, ...]:
    for n in names:
        if n not in SPACE:
            raise ValueError(f"tune: no search space for {n!r} (tunable: {', '.join(SPACE)})")
        describe(n)
    return tuple(names)


def report_json(out: Path, **parts) -> dict:
    report = {"experiment": "tune", **parts}
    (out / "report.json").write_text(json.dumps(report, indent=1))
    return report

