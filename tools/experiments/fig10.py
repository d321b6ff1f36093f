"""fig10: the controller comparison of section VI on randomized peg arrays (Fig. 10).

The open-loop `serpenoid` (the reference) and the paper's six controllers (`cpg`,
`cpg-force`, `single-amplitude`, `three-windows`, `six-windows`, `nine-windows`), eta = 1.5,
A0 = 1, omega = 1, every other constant at the registry's default and the same for all;
F_offset from `sea experiment calibrate`. Trial i runs on the random board `pegs:SEED+i`
(the same boards for every controller). The snake starts just inside the board's entry edge
(x = 0), head first, pointing in (+x).

A trial ends as the paper's did, when the front half of the robot leaves the convex hull of
the pegs ("through", past the far side or a side), or at 120 s; or when the centre of mass
crosses back over the entry edge, or the front half leaves the hull back past the first pegs
("backed out": the body is off the board behind it). A trial that runs its time is "stalled"
if its last periods went nowhere (sim.world.progress), otherwise "timed out".

Metrics, from sim.world.progress (the centre of mass's path sampled once per nominal wave period
from the end of the ramp-in, whole periods only):
- progress: the displacement along the entry direction, through the pegs; per cycle it is the
  figure the paired comparisons use (higher is better, negative is backwards);
- cycles per metre, section VI's metric: cycles over the period-sampled arc length;
- stalls and thrashing: the fraction of periods stalled, the peak joint torque, and the share
  of control cycles with some module at its torque limit.

Each controller also runs once on the peg-free floor for the trial's time: the floor's own
drift, its baseline. On an isotropic dry floor a serpenoid drifts tail first (docs/
simulator.md, "The floor's drift"), and the experiment must not mistake that for progress.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from sea_modules.protocol.registers import register
from sim.world.pegs import ENTRY_X, front_half_outside

from ..logs.reader import read_messages
from . import physics
from .calibrate import load_offsets
from .constants import constants_of, controllers_of
from .trial import Trial
from .session import daemon_run, held_at
from .stats import mean_sd, median, paired_permutation

REFERENCE = "serpenoid"
CONTROLLERS = (REFERENCE, "cpg", "cpg-force", "single-amplitude", "three-windows",
               "six-windows", "nine-windows")
SEED = 1100  # boards 1100.. were first run after every choice of the progress issue was made
TRIAL_TIME = 120.0
RAMP = 2.0
THROUGH, BACKED_OUT = "front half left the pegs", "backed out through the entry edge"
# where the front half left the pegs' hull: past the far edge, or through a side (the paper's
# rule counts both as through; the far side is the traversal a reader expects). A front half
# that leaves back past the first pegs has backed out, not got through
EXITS = {"far": "the far side", "side": "a side"}
OUTCOMES = ("through", "timed out", "stalled", "backed out")
AT_LIMIT = 0.99  # |torque| at this share of torque_limit counts as at the limit
COMPLIANT = ("cpg-force", "single-amplitude", "three-windows", "six-windows", "nine-windows")
# the paper's findings, as (better, worse) pairs of controllers: more progress per cycle wins
CLAIMS = {
    "shape compliance improves on the CPG": [(c, "cpg") for c in COMPLIANT],
    "windows beat single amplitude": [(c, "single-amplitude") for c in
                                      ("three-windows", "six-windows", "nine-windows")],
    "nine windows beat CPG with force": [("nine-windows", "cpg-force")],
    "compliance improves on open loop": [(c, REFERENCE) for c in COMPLIANT],
}


def controllers(opts) -> tuple[str, ...]:
    """The reference and the paper's six, or --controllers (any snake18 controller of the
    registry)."""
    return controllers_of(opts, CONTROLLERS)


def trials(opts) -> list[Trial]:
    time = opts.time or TRIAL_TIME
    seed = SEED if opts.seed is None else opts.seed
    names = controllers(opts)
    tables = constants_of(opts)
    floor = {"physics": physics.of(opts), "contact_time": physics.contact_time_of(opts),
             "floor_drag": physics.floor_drag_of(opts)}
    if getattr(opts, "imu_divider", None) is not None:  # the IMU frames on (or off) for all
        floor["imu_divider"] = opts.imu_divider
    if getattr(opts, "heading", None) is not None:  # every controller with a held heading
        floor["heading"] = math.radians(opts.heading)
    boards = [Trial("fig10", f"{c}/seed{s}", {"controller": c, "seed": s, "time": time,
                                              "constants": tables.get(c, {}), **floor},
                    str(opts.out), seconds=time + RAMP)
              for s in range(seed, seed + (opts.trials or 5)) for c in names]
    drift = [Trial("fig10", f"{c}/free", {"controller": c, "seed": None, "time": time,
                                          "constants": tables.get(c, {}), **floor},
                   str(opts.out), seconds=time + RAMP) for c in names]
    return boards + drift


def _ended(backend) -> str | None:
    """The trial's end on a peg board, in either engine (the backend's ground truth)."""
    if front_half_outside(backend.pegs, backend.module_positions()):
        side = exit_side(backend)  # a front half back out past the first pegs: backed out
        return BACKED_OUT if side == "entry" else f"{THROUGH} past {EXITS[side]}"
    if backend.centre_of_mass()[0] < ENTRY_X:
        return BACKED_OUT
    return None


def exit_side(backend) -> str:
    """Where the front half left the pegs: its centroid beyond the last pegs' x ("far"),
    before the first pegs' x ("entry"), or else beside them ("side")."""
    modules = backend.module_positions()[:, :2]
    front = modules[: len(modules) // 2].mean(axis=0)
    x = backend.pegs.centres[:, 0]
    return "far" if front[0] > x.max() else "entry" if front[0] < x.min() else "side"


def exit_of(end: str) -> str | None:
    """The exit ("far" or "side") a trial's end names (None if it did not get
    through)."""
    return next((k for k, e in EXITS.items() if end == f"{THROUGH} past {e}"), None)


def outcome(end: str, stalled: bool) -> str:
    """One of OUTCOMES, from the trial's end and its last periods."""
    if exit_of(end) is not None:
        return "through"
    if end == BACKED_OUT:
        return "backed out"
    return "stalled" if stalled else "timed out"


def torques(log: Path, after: float) -> tuple[float, float]:
    """From the log's /joints: the peak |joint torque| the modules reported after `after` s,
    and the share of those control cycles in which some module was at its torque limit."""
    limit = AT_LIMIT * register("torque_limit").default
    peak, at, n = 0.0, 0, 0
    for _, t, m in read_messages(log, {"/joints"}):
        if t >= after and m.get("phase", "run") == "run":  # control cycles, not the ramp-out
            tau = np.abs(m["torque"])
            peak = max(peak, float(tau.max()))
            at += bool((tau >= limit).any())
            n += 1
    return peak, (at / n if n else 0.0)


def run(trial: Trial) -> dict:
    p = trial.params
    c, seed = p["controller"], p["seed"]
    offsets = load_offsets()
    constants = {"friction_offset": offsets[c]} if c in offsets else {}
    constants.update(p.get("constants") or {})
    board = seed is not None
    engine = p.get("physics", "planar")
    world = physics.twin(f"pegs:{seed}" if board else "free", engine)
    log = Path(trial.out) / "logs" / f"{c}-{'seed' + str(seed) if board else 'free'}.mcap"
    heading = p.get("heading")
    s = daemon_run(c, constants, world, p["time"] - RAMP, log, ramp=RAMP,
                   until=_ended if board else None, world_options=physics.world_options(p),
                   imu_divider=p.get("imu_divider"),
                   wrap=held_at(heading))
    return {"controller": c, "seed": seed, "world": world, "physics": engine, "heading": heading,
            "contact_time_s": p.get("contact_time"), "floor_drag": p.get("floor_drag"),
            **trial_metrics(s, log),
            "displacement_m": s["displacement_m"], "wall_s": s["wall_s"], "log": str(log),
            "constants": constants}


def trial_metrics(s: dict, log: Path) -> dict:
    """A board trial's metrics, from the daemon's summary `s` and its log (the torques)."""
    peak, at_limit = torques(log, RAMP)
    return {"outcome": outcome(s["reason"], s["stalled"]), "end": s["reason"],
            "exit": exit_of(s["reason"]),
            "time_s": s["control_time_s"], "cycles": s["cycles"],
            "progress_m": s["progress_m"],
            "progress_per_cycle_m": s["progress_m"] / s["cycles"] if s["cycles"] else None,
            "distance_m": s["distance_m"], "cycles_per_m": s["cycles_per_m"],
            "path_length_m": s["path_length_m"], "stalled_fraction": s["stalled_fraction"],
            "stalled": s["stalled"], "peak_torque_nm": peak, "time_at_torque_limit": at_limit}


def _column(rows: list[dict], key: str) -> list[float]:
    return [r[key] if r[key] is not None else float("nan") for r in rows]


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    names = controllers(opts)
    on_boards = [r for r in results if r["seed"] is not None]
    drift = {r["controller"]: r for r in results if r["seed"] is None}
    by = {c: sorted((r for r in on_boards if r["controller"] == c), key=lambda r: r["seed"])
          for c in names}
    table = {}
    for c, rows in by.items():
        rate = _column(rows, "progress_per_cycle_m")
        mean, sd = mean_sd(rate)
        table[c] = {"progress_per_cycle_mean": mean, "progress_per_cycle_sd": sd,
                    "n": len(rows), "progress_per_cycle": rate,
                    "cycles_per_m": _column(rows, "cycles_per_m"),
                    "cycles_per_m_median": median(_column(rows, "cycles_per_m")),
                    "outcomes": {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES},
                    "through_far_side": sum(r.get("exit") == "far" for r in rows),
                    "time_through_s": median([r["time_s"] for r in rows
                                              if r["outcome"] == "through"]),
                    "trial_outcomes": [r["outcome"] for r in rows],
                    "stalled_fraction": float(np.nanmean(_column(rows, "stalled_fraction"))),
                    "trial_stalled_fraction": _column(rows, "stalled_fraction"),
                    "peak_torque_nm": max(r["peak_torque_nm"] for r in rows),
                    "trial_peak_torque_nm": _column(rows, "peak_torque_nm"),
                    "time_at_torque_limit": float(np.mean(_column(rows, "time_at_torque_limit"))),
                    "trial_time_at_torque_limit": _column(rows, "time_at_torque_limit"),
                    "drift_per_cycle_m": drift[c]["progress_per_cycle_m"] if c in drift else None}
    claims = {}
    for claim, pairs in CLAIMS.items():
        rows = []
        for better, worse in pairs:
            if better not in by or worse not in by:
                continue
            a, b = _column(by[better], "progress_per_cycle_m"), _column(by[worse],
                                                                        "progress_per_cycle_m")
            diff, pval = paired_permutation(a, b)
            rows.append({"better": better, "worse": worse, "mean_difference": diff,
                         "p_two_sided": pval, "papers_direction": diff > 0,
                         "wins": int(sum(x > y for x, y in zip(a, b))), "pairs": len(a)})
        if rows:
            claims[claim] = rows
    doc = {"experiment": "fig10", "physics": physics.of(opts),
           "contact_time_s": physics.contact_time_of(opts),
           "floor_drag": physics.floor_drag_of(opts),
           "seeds": sorted({r["seed"] for r in on_boards}),
           "trial_time_s": trials[0].params["time"], "table": table, "claims": claims,
           "trials": results}
    out.mkdir(parents=True, exist_ok=True)
    (out / "fig10.json").write_text(json.dumps(doc, indent=2) + "\n")
    write_csv(out / "fig10.csv", results)
    (out / "fig10.md").write_text(markdown(doc))
    plot(out / "fig10.png", table)
    return {"experiment": "fig10", "physics": physics.of(opts), "table": table, "claims": claims,
            "files": [str(out / f) for f in ("fig10.png", "fig10.json", "fig10.csv",
                                             "fig10.md")]}


CSV_COLUMNS = ["controller", "seed", "world", "physics", "outcome", "exit", "progress_m",
               "progress_per_cycle_m", "cycles", "distance_m", "cycles_per_m", "path_length_m",
               "stalled_fraction", "peak_torque_nm", "time_at_torque_limit", "time_s", "end"]


def write_csv(path: Path, results: list[dict]) -> None:
    """A row per trial (CSV_COLUMNS)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for r in results:
            w.writerow([r[k] for k in CSV_COLUMNS])


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def markdown(doc: dict) -> str:
    cm = 100.0
    lines = [f"Boards {doc['seeds'][0]}..{doc['seeds'][-1]}, trials of up to "
             f"{doc['trial_time_s']:g} s. Progress per cycle in cm (higher is better); "
             "cycles per metre is section VI's metric over the period-sampled path.", "",
             "| controller | progress per cycle, mean | sd | trials | cycles/m, median | "
             "through / timed out / stalled / backed out | through the far side | "
             "time through, median | periods stalled | peak torque | "
             "time at torque limit | drift on the free floor, per cycle |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c, row in doc["table"].items():
        trials = ", ".join(f"{cm * x:+.1f}" for x in row["progress_per_cycle"])
        outcomes = " / ".join(str(row["outcomes"][o]) for o in OUTCOMES)
        drift = row["drift_per_cycle_m"]
        lines.append(f"| {c} | {cm * row['progress_per_cycle_mean']:+.2f} | "
                     f"{cm * row['progress_per_cycle_sd']:.2f} | {trials} | "
                     f"{_fmt(row['cycles_per_m_median'], '.1f')} | {outcomes} | "
                     f"{row['through_far_side']} | {_fmt(row['time_through_s'], '.1f')} s | "
                     f"{100 * row['stalled_fraction']:.0f} % | {row['peak_torque_nm']:.2f} N m | "
                     f"{100 * row['time_at_torque_limit']:.1f} % | "
                     + (f"{cm * drift:+.2f} |" if drift is not None else "- |"))
    lines += ["", "| paper's finding | pair | mean difference (cm per cycle) | boards won | "
              "p (sign-flip, two-sided) | the paper's direction |", "|---|---|---|---|---|---|"]
    for claim, rows in doc["claims"].items():
        for r in rows:
            lines.append(f"| {claim} | {r['better']} > {r['worse']} | "
                         f"{cm * r['mean_difference']:+.2f} | {r['wins']}/{r['pairs']} | "
                         f"{r['p_two_sided']:.3f} | {'yes' if r['papers_direction'] else 'no'} |")
    n = min((r["pairs"] for rows in doc["claims"].values() for r in rows), default=0)
    if n:
        lines += ["", f"With {n} boards the smallest p the sign-flip test can give is "
                      f"{2 / 2 ** n:.4f}."]
    return "\n".join(lines) + "\n"


COLOURS = {"through": "tab:green", "timed out": "black", "stalled": "tab:orange",
           "backed out": "tab:red"}
MEAN = "tab:brown"  # the controller's mean and sd: a colour no outcome has


def plot(path: Path, table: dict) -> None:
    """Fig. 10's figure (`figure`), as a PNG."""
    fig = figure(table)
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt
    plt.close(fig)


def figure(table: dict):
    """Fig. 10's layout, a bar per trial and, wider behind them, a bar at the mean with the
    sd (its own colour and legend entry): progress per cycle, and section VI's cycles per
    metre, trials coloured by how they ended; below them the stalls and the thrashing, per
    trial."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    fig, (top, bottom, thrash) = plt.subplots(3, 1, figsize=(9, 9.5), sharex=True)
    cap = 40.0
    for i, row in enumerate(table.values()):
        for x, o, cpm in zip(row["progress_per_cycle"], row["trial_outcomes"],
                             row["cycles_per_m"]):
            top.hlines(100 * x, i - 0.25, i + 0.25, color=COLOURS[o], lw=1.5, zorder=3)
            if cpm > cap:
                bottom.plot(i, cap, marker="^", color=COLOURS[o])
            else:
                bottom.hlines(cpm, i - 0.25, i + 0.25, color=COLOURS[o], lw=1.5)
        top.hlines(100 * row["progress_per_cycle_mean"], i - 0.4, i + 0.4, color=MEAN, lw=5,
                   alpha=0.6, zorder=2)
        top.errorbar(i, 100 * row["progress_per_cycle_mean"],
                     yerr=100 * row["progress_per_cycle_sd"], color=MEAN, capsize=6, lw=1,
                     zorder=2)
        if row["drift_per_cycle_m"] is not None:
            top.plot(i, 100 * row["drift_per_cycle_m"], marker="x", color="tab:blue")
    top.axhline(0, color="grey", lw=0.8)
    top.set_ylabel("progress through the pegs\nper cycle, cm (higher is better)")
    fig.suptitle("Fig. 10: controllers on randomized peg arrays")
    bottom.set_ylabel(f"cycles per metre (section VI)\nlower is better; ^ above {cap:g}")
    bottom.set_ylim(0, cap * 1.05)
    torque = thrash.twinx()
    for i, row in enumerate(table.values()):
        jitter = np.linspace(-0.2, 0.2, max(1, row["n"]))
        thrash.plot(i - 0.05 + jitter, 100 * np.asarray(row["trial_stalled_fraction"]), "o",
                    color="tab:orange", ms=4)
        thrash.plot(i + 0.05 + jitter, 100 * np.asarray(row["trial_time_at_torque_limit"]), "s",
                    color="tab:purple", ms=4)
        torque.plot(i + jitter, row["trial_peak_torque_nm"], "_", color="grey", ms=8)
    thrash.set_ylabel("per trial, %:\nperiods stalled (o),\ntime at torque limit (s)")
    thrash.set_ylim(-5, 105)
    torque.set_ylabel("peak joint torque, N m (-)")
    torque.set_ylim(0, 1.05 * register("torque_limit").default)
    thrash.set_xticks(range(len(table)), [c.replace("-", "\n") for c in table], fontsize=9)
    handles = [Line2D([], [], color=v, lw=2, label=f"trial: {k}") for k, v in COLOURS.items()]
    handles.append(Line2D([], [], color=MEAN, lw=5, alpha=0.6, label="mean, sd"))
    handles.append(Line2D([], [], color="tab:blue", marker="x", lw=0, label="drift, free floor"))
    top.legend(handles=handles, fontsize=8, ncol=3, loc="lower center", bbox_to_anchor=(0.5, 1.0),
               frameon=False)
    for ax in (top, bottom, thrash):
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig
