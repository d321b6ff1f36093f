"""fig7: torsional compliance over a rock pile (section IV-C, Fig. 7).

`torsional-windows` with omega = 1 (three twisting windows, phi_k compliant), the same shape
held (`compliant = []`) and the open-loop `serpenoid`, each on the seeded rock piles
`rocks:SEED+i` (the same piles for all), for up to 60 s. Reported, from sim.world.progress (the
centre of mass in the floor's plane, sampled once per nominal wave period from the end of the
ramp-in, whole periods only): forward progress into the pile (along +x), the stalled rate
(the last periods went nowhere), and cycles per metre over the period-sampled path, with
paired comparisons of progress against the serpenoid. Beside them, from the same ground truth,
each trial's heading walk (tools.experiments.heading): how far the body's axis turned, how much
of its sideways movement came from turning and how much from slipping across its axis, and per
controller the pooled heading diffusion with the chance that a walk of that size alone stays
within the piles' sides (a second figure beside the over-count).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from . import heading
from .session import held_at
from .constants import constants_of, controllers_of
from .trial import Trial
from .stats import mean_sd, median, paired_permutation
from .world3d import run_3d

CONTROLLERS = {"torsional-windows": ("torsional-windows", {}),
               "torsional-held": ("torsional-windows", {"compliant": []}),
               "serpenoid": ("serpenoid", {})}
SEED, TIME = 2000, 60.0
OVER = "over the pile"  # the end of a trial whose front half passed the pile's far edge
LEFT_BY_A_SIDE = "left the pile by a side"  # wholly past a side (or past the far edge beyond one)
BACKED_OUT = "backed out of the pile"  # wholly back past the near edge


def names(opts) -> list[str]:
    """fig7's three runs, or --controllers: any of them or any snake18 registry name."""
    return list(controllers_of(opts, tuple(CONTROLLERS), own=tuple(CONTROLLERS)))


def pile_box(world: str) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) that the pile's rocks reach: each rock's centre plus or
    minus its half-diagonal (`Rock.reach`). x_max is the far edge."""
    from sim.physics.mujoco.worlds import parse_world_3d
    rocks = parse_world_3d(world).rocks
    return (min(r.centre[0] - r.reach for r in rocks), max(r.centre[0] + r.reach for r in rocks),
            min(r.centre[1] - r.reach for r in rocks), max(r.centre[1] + r.reach for r in rocks))


def pile_exit(box: tuple[float, float, float, float]):
    """The end condition: the front half (modules 1 to 9) has left the pile's box. Past the
    far edge with every one of its modules within the box's sides is over the pile; wholly
    past a side, or back past the near edge, is a way out that does not count (a snake that
    leaves by a side and comes round outside the rocks has not crossed them)."""
    x_min, x_max, y_min, y_max = box

    def ended(backend) -> str | None:
        front = backend.module_positions()[: backend.n // 2]
        x, y = front[:, 0], front[:, 1]
        if x.min() > x_max and y.min() >= y_min and y.max() <= y_max:
            return OVER
        if y.min() > y_max or y.max() < y_min or (x.min() > x_max):
            return LEFT_BY_A_SIDE
        if x.max() < x_min:
            return BACKED_OUT
        return None
    return ended


def trials(opts) -> list[Trial]:
    seed = SEED if opts.seed is None else opts.seed
    tables = constants_of(opts)
    held = ({"heading": math.radians(opts.heading)}  # every controller with a held heading
            if getattr(opts, "heading", None) is not None else {})
    return [Trial("fig7", f"{c}/seed{s}", {"controller": c, "seed": s,
                                           "time": opts.time or TIME,
                                           "constants": tables.get(c, {}), **held},
                  str(opts.out), seconds=opts.time or TIME)
            for s in range(seed, seed + (opts.trials or 5)) for c in names(opts)]


def run(trial: Trial) -> dict:
    p = trial.params
    name, constants = CONTROLLERS.get(p["controller"], (p["controller"], {}))
    constants = {**constants, **(p.get("constants") or {})}  # --constants over fig7's own
    log = Path(trial.out) / "logs" / f"{p['controller']}-seed{p['seed']}.mcap"
    first = p["seed"] == SEED and p["controller"] == "torsional-windows"
    world = f"rocks:{p['seed']}"
    summary, samples, how = run_3d(name, constants, world, p["time"] - 1.0, log,
                                   picture_at=p["time"] - 0.2 if first else None,
                                   until=pile_exit(pile_box(world)), sample=_pose,
                                   wrap=held_at(p.get("heading")))
    t, axis, x, y = np.array(samples, dtype=float).reshape(-1, 4).T
    turns = heading.walk(t, axis, np.column_stack([x, y]), summary["wave_period_s"],
                         start=summary["measured_from_s"])
    return {"controller": p["controller"], "seed": p["seed"],
            "over": summary["reason"] == OVER, "end": summary["reason"],
            "progress_m": summary["progress_m"], "stuck": summary["stalled"],
            "cycles": summary["cycles"], "cycles_per_m": summary["cycles_per_m"],
            "distance_m": summary["distance_m"], "path_length_m": summary["path_length_m"],
            "stalled_fraction": summary["stalled_fraction"],
            "time_s": summary["control_time_s"], "heading": turns.as_dict(),
            "log": str(log), "constants": constants,
            "picture": str(log.with_suffix(".png")) if how else None, "picture_made_by": how}


def _pose(backend) -> tuple[float, float, float, float]:
    """(t, body axis, centre of mass x, y): what the heading walk is measured from."""
    centre = backend.centre_of_mass()
    return (backend.time, heading.body_axis(backend.module_positions()), float(centre[0]),
            float(centre[1]))


def pile_extent(seeds) -> tuple[float, float]:
    """The piles' mean length from the front half's last module at the start (half a body
    length behind the head, which lies at x = 0) to the far edge, and their mean half-width."""
    from sim.world.robots import SNAKE18
    boxes = [pile_box(f"rocks:{s}") for s in seeds]
    return (float(np.mean([b[1] for b in boxes])) + SNAKE18.body_length / 2,
            float(np.mean([(b[3] - b[2]) / 2 for b in boxes])))


def heading_summary(rows: list[dict], length: float, half_width: float, needed: float) -> dict:
    """The controller's heading walk over its trials (tools.experiments.heading): the pooled
    diffusion (squared heading steps over all trials' metres), the mean sideways movement
    made by turning and by slipping (absolute values), and how often a heading walk of that
    diffusion alone would cross piles `length` m long within `half_width` m (pile_extent);
    `needed` is the diffusion at which that chance is 4 in 5. Beside it, the end-to-end
    figure (each trial's whole turn squared, over all trials' metres): a random walk gives
    both the same; turns that persist from window to window make it the larger, and the
    chance then an upper bound."""
    walks = [r["heading"] for r in rows]
    metres = sum(w["length_m"] for w in walks)
    squares = sum(w["diffusion_deg2_per_m"] * w["length_m"] for w in walks
                  if w["diffusion_deg2_per_m"] is not None)
    diffusion = squares / metres if metres > 0 else None
    whole = sum(w["heading_change_deg"] ** 2 for w in walks) / metres if metres > 0 else None
    return {"diffusion_deg2_per_m": None if diffusion is None else round(diffusion, 1),
            "end_to_end_deg2_per_m": None if whole is None else round(whole, 1),
            "lateral_turned_m": round(float(np.mean([abs(w["lateral_turned_m"]) for w in walks])), 3),
            "lateral_slipped_m": round(float(np.mean([abs(w["lateral_slipped_m"]) for w in walks])), 3),
            "pile_length_m": round(length, 3), "pile_half_width_m": round(half_width, 3),
            "chance_within": None if diffusion is None
            else heading.chance_within(diffusion, half_width, length),
            "diffusion_for_4_of_5": needed}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    by = {c: sorted((r for r in results if r["controller"] == c), key=lambda r: r["seed"])
          for c in names(opts)}
    # every controller ran on the same piles: their extent, and the walk 4 of 5 needs, once
    length, half_width = pile_extent(sorted({r["seed"] for r in results}))
    needed = heading.diffusion_for(0.8, half_width, length)
    table = {}
    for c, rows in by.items():
        progress = [r["progress_m"] for r in rows]
        cpm = [r["cycles_per_m"] for r in rows]
        table[c] = {"progress_mean": mean_sd(progress)[0], "progress_sd": mean_sd(progress)[1],
                    "cycles_per_m_median": median(cpm),
                    "stuck": sum(r["stuck"] for r in rows), "n": len(rows),
                    "over": sum(r["over"] for r in rows),
                    "heading": heading_summary(rows, length, half_width, needed),
                    "progress": progress}
    comparisons = []
    for c in [c for c in by if c != "serpenoid" and "serpenoid" in by]:
        diff, p = paired_permutation([r["progress_m"] for r in by[c]],
                                     [r["progress_m"] for r in by["serpenoid"]])
        comparisons.append({"pair": f"{c} - serpenoid", "progress_difference_m": diff,
                            "p_two_sided": p})
    doc = {"experiment": "fig7", "table": table, "comparisons": comparisons, "trials": results}
    (out / "fig7.json").write_text(json.dumps(doc, indent=2) + "\n")
    with open(out / "fig7.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["controller", "seed", "progress_m", "over", "stuck", "cycles_per_m",
                    "distance_m", "end", "heading_change_deg", "lateral_turned_m",
                    "lateral_slipped_m"])
        for r in results:
            h = r["heading"]
            w.writerow([r["controller"], r["seed"], r["progress_m"], r["over"], r["stuck"],
                        r["cycles_per_m"], r["distance_m"], r["end"], h["heading_change_deg"],
                        h["lateral_turned_m"], h["lateral_slipped_m"]])
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for i, (c, row) in enumerate(table.items()):
        for x in row["progress"]:
            ax.hlines(x, i - 0.25, i + 0.25, color="black")
        ax.hlines(row["progress_mean"], i - 0.35, i + 0.35, color="red", lw=3)
        ax.errorbar(i, row["progress_mean"], yerr=row["progress_sd"], color="red", capsize=6)
    ax.set_xticks(range(len(table)), list(table))
    ax.set_ylabel("forward progress, m")
    ax.set_title("Fig. 7: over rock piles")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "fig7.png", dpi=110)
    plt.close(fig)
    pictures = [r["picture"] for r in results if r["picture"]]
    return {"experiment": "fig7", "table": table, "comparisons": comparisons,
            "files": [str(out / f) for f in ("fig7.png", "fig7.json", "fig7.csv")] + pictures}
