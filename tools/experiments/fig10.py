"""fig10: the controller comparison of section VI on randomized peg arrays (Fig. 10).

Six controllers (`cpg`, `cpg-force`, `single-amplitude`, `three-windows`, `six-windows`,
`nine-windows`), eta = 1.5, A0 = 1, omega = 1, every other constant at the registry's
default and the same for all; F_offset from `sea experiment calibrate`. Trial i runs on the
random board `pegs:SEED+i` (the same boards for every controller), from the board's edge,
until 120 s or until the front half of the robot leaves the convex hull of the pegs.

Metric: cycles per metre, cycles = omega t / 2 pi (nominal waves passed head to tail) over
the trial's control time, distance = arc length of the centre of mass's path.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from controller.registry import describe

from .calibrate import load_offsets
from .runner import Trial
from .session import daemon_run
from .stats import mean_sd, paired_permutation

CONTROLLERS = ("cpg", "cpg-force", "single-amplitude", "three-windows", "six-windows",
               "nine-windows")
SEED = 1000  # boards 1000.. were not looked at while the constants were chosen
TRIAL_TIME = 120.0
RAMP = 2.0
# the paper's findings, as (better, worse) pairs: lower cycles per metre is better
CLAIMS = {
    "shape compliance improves on the CPG": [(c, "cpg") for c in CONTROLLERS[1:]],
    "windows beat single amplitude": [(c, "single-amplitude") for c in
                                      ("three-windows", "six-windows", "nine-windows")],
    "nine windows beat CPG with force": [("nine-windows", "cpg-force")],
}


def controllers(opts) -> tuple[str, ...]:
    """The paper's six, or --controllers (any snake18 controller of the registry, e.g. the
    open-loop `serpenoid` as a reference)."""
    if not getattr(opts, "controllers", None):
        return CONTROLLERS
    names = tuple(n.strip() for n in opts.controllers.split(",") if n.strip())
    for n in names:
        if describe(n).robot != "snake18":
            raise ValueError(f"--controllers: {n} is a {describe(n).robot} controller")
    if len(set(names)) != len(names):
        raise ValueError(f"--controllers: {opts.controllers!r} names one twice")
    return names


def trials(opts) -> list[Trial]:
    time = opts.time or TRIAL_TIME
    seed = SEED if opts.seed is None else opts.seed
    return [Trial("fig10", f"{c}/seed{s}", {"controller": c, "seed": s, "time": time},
                  str(opts.out))
            for s in range(seed, seed + (opts.trials or 5)) for c in controllers(opts)]


def _left_the_pegs(backend) -> str | None:
    return "front half left the pegs" if backend.world.front_half_outside() else None


def run(trial: Trial) -> dict:
    p = trial.params
    c, seed = p["controller"], p["seed"]
    offsets = load_offsets()
    constants = {"friction_offset": offsets[c]} if c in offsets else {}
    log = Path(trial.out) / "logs" / f"{c}-seed{seed}.mcap"
    s = daemon_run(c, constants, f"pegs:{seed}", p["time"] - RAMP, log, ramp=RAMP,
                   until=_left_the_pegs)
    return {"controller": c, "seed": seed, "cycles_per_m": s["cycles_per_m"],
            "cycles": s["cycles"], "distance_m": s["distance_m"], "time_s": s["control_time_s"],
            "end": s["reason"], "displacement_m": s["displacement_m"],
            "wall_s": s["wall_s"], "log": str(log), "constants": constants}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    names = controllers(opts)
    by = {c: [r for r in results if r["controller"] == c] for c in names}
    table = {}
    for c, rows in by.items():
        values = [r["cycles_per_m"] for r in rows]
        mean, sd = mean_sd(values)
        table[c] = {"mean": mean, "sd": sd, "n": len(values), "trials": values,
                    "left_the_pegs": sum(r["end"] == "front half left the pegs" for r in rows)}
    claims = {}
    for claim, pairs in CLAIMS.items():
        rows = []
        for better, worse in pairs:
            if better not in by or worse not in by:
                continue
            a = [r["cycles_per_m"] for r in sorted(by[better], key=lambda r: r["seed"])]
            b = [r["cycles_per_m"] for r in sorted(by[worse], key=lambda r: r["seed"])]
            diff, pval = paired_permutation(a, b)
            rows.append({"better": better, "worse": worse, "mean_difference": diff,
                         "p_two_sided": pval, "papers_direction": diff < 0,
                         "wins": int(sum(x < y for x, y in zip(a, b))), "pairs": len(a)})
        if rows:
            claims[claim] = rows
    doc = {"experiment": "fig10", "seeds": sorted({r["seed"] for r in results}),
           "trial_time_s": trials[0].params["time"], "table": table, "claims": claims,
           "trials": results}
    out.mkdir(parents=True, exist_ok=True)
    (out / "fig10.json").write_text(json.dumps(doc, indent=2) + "\n")
    with open(out / "fig10.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["controller", "seed", "cycles_per_m", "cycles", "distance_m", "time_s", "end"])
        for r in results:
            w.writerow([r["controller"], r["seed"], r["cycles_per_m"], r["cycles"],
                        r["distance_m"], r["time_s"], r["end"]])
    (out / "fig10.md").write_text(markdown(doc))
    plot(out / "fig10.png", table)
    return {"experiment": "fig10", "table": table, "claims": claims,
            "files": [str(out / f) for f in ("fig10.png", "fig10.json", "fig10.csv",
                                             "fig10.md")]}


def markdown(doc: dict) -> str:
    lines = [f"Seeds {doc['seeds'][0]}..{doc['seeds'][-1]}, trials of up to "
             f"{doc['trial_time_s']:g} s.", "",
             "| controller | cycles per metre, mean | sd | trials | left the pegs |",
             "|---|---|---|---|---|"]
    for c, row in doc["table"].items():
        trials = ", ".join(f"{x:.2f}" for x in row["trials"])
        lines.append(f"| {c} | {row['mean']:.2f} | {row['sd']:.2f} | {trials} | "
                     f"{row['left_the_pegs']}/{row['n']} |")
    lines += ["", "| paper's finding | pair | mean difference (cycles/m) | boards won | "
              "p (sign-flip, two-sided) | the paper's direction |", "|---|---|---|---|---|---|"]
    for claim, rows in doc["claims"].items():
        for r in rows:
            lines.append(f"| {claim} | {r['better']} < {r['worse']} | "
                         f"{r['mean_difference']:+.2f} | {r['wins']}/{r['pairs']} | "
                         f"{r['p_two_sided']:.3f} | {'yes' if r['papers_direction'] else 'no'} |")
    n = min((r["pairs"] for rows in doc["claims"].values() for r in rows), default=0)
    if n:
        lines += ["", f"With {n} boards the smallest p the sign-flip test can give is "
                      f"{2 / 2 ** n:.4f}."]
    return "\n".join(lines) + "\n"


def plot(path: Path, table: dict) -> None:
    """Fig. 10's layout: a black bar per trial, a red bar at the mean with the sd."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, (c, row) in enumerate(table.items()):
        for x in row["trials"]:
            ax.hlines(x, i - 0.25, i + 0.25, color="black", lw=1.5)
        ax.hlines(row["mean"], i - 0.35, i + 0.35, color="red", lw=3)
        ax.errorbar(i, row["mean"], yerr=row["sd"], color="red", capsize=6, lw=1)
    ax.set_xticks(range(len(table)), [c.replace("-", "\n") for c in table], fontsize=9)
    ax.set_ylabel("cycles per metre (lower is better)")
    ax.set_title("Fig. 10: controllers on randomized peg arrays")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
