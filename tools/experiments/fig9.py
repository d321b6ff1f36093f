"""fig9: the hexapod levelling itself on a rising platform, from joint torques alone (Fig. 9).

The hexapod stands in eq. (19)'s stance (A = 0.5 on every leg, beta = [1, -1]) on the MuJoCo
floor (`platform`). From t = 4 s a slab under its left feet rises 3 cm over 0.5 s. Three runs,
through the daemon on the embedded simulated modules:
- `stiff`: the stance held open loop;
- `per-leg`: section V as written, `hexapod-anti-compliant` (one amplitude per leg,
  F_sigma = F_g - J^T tau_ext);
- `level`: `hexapod-level`, the same legs by body height H and roll R, R anti-compliant.

F_g is measured in the nominal stance, as the paper does: the held stance on the same floor,
J^T tau_ext averaged from 1 s to the rise. The body's roll is the simulator's ground truth, for
the report only; the controllers see joint torques and nothing else.

Check: `level` settles at no more than half the stiff stance's roll (the issue's target). The
settled roll is the mean over the last 2 s. Each run also leaves a picture of the robot just
before its end (`logs/RUN.png`: MuJoCo's offscreen renderer, or the matplotlib projection).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .trial import Trial
from .session import shape_series
from .world3d import run_3d

HEIGHT, RISE_AT, END = 0.03, 4.0, 12.0
RAMP = 0.5
RUNS = {"stiff": ("hexapod-level", {"compliant": []}),
        "per-leg": ("hexapod-anti-compliant", {}),
        "level": ("hexapod-level", {})}
HELD = {"per-leg": ("hexapod-anti-compliant", {"compliant": []}),
        "level": ("hexapod-level", {"compliant": []})}


def world(rise_at: float = RISE_AT) -> str:
    return f"platform:{HEIGHT:g}:{rise_at:g}"


def _run(controller: str, constants: dict, duration: float, log: Path, rise_at: float,
         picture_at: float | None = None):
    summary, rolls, how = run_3d(
        controller, constants, world(rise_at), duration, log, robot="hexapod12", ramp=RAMP,
        sample=lambda b: (b.time, b.trunk_roll()), picture_at=picture_at,
        view={"azimuth": 180.0, "elevation": -10.0, "distance": 0.9})
    summary["picture"] = how
    return np.array(rolls), summary


def gravity_feed_forward(name: str, out: Path, rise_at: float) -> list[float]:
    """F_g: J^T tau_ext in the nominal stance, held, from 1 s to the rise."""
    controller, constants = HELD[name]
    log = out / f"{name}-held.mcap"
    _run(controller, constants, rise_at - RAMP, log, rise_at)
    s = shape_series(log)
    keep = (s["t"] >= 1.0) & (s["t"] < rise_at)
    return s["projected"][keep].mean(axis=0).round(6).tolist()


def trials(opts) -> list[Trial]:
    end = opts.time or END
    rise = min(RISE_AT, end / 3)
    return [Trial("fig9", name, {"end": end, "rise_at": rise}, str(opts.out), seconds=end)
            for name in RUNS]


def run(trial: Trial) -> dict:
    out = Path(trial.out) / "logs"
    out.mkdir(parents=True, exist_ok=True)
    name, end, rise = trial.key, trial.params["end"], trial.params["rise_at"]
    controller, constants = RUNS[name]
    constants = dict(constants)
    if name in HELD:
        constants["gravity"] = gravity_feed_forward(name, out, rise)
    log = out / f"{name}.mcap"
    rolls, summary = _run(controller, constants, end - RAMP, log, rise, picture_at=end - 0.2)
    s = shape_series(log)
    settled = rolls[rolls[:, 0] >= end - 2.0, 1]
    return {"run": name, "controller": controller, "constants": constants,
            "roll_t": rolls[:, 0].round(3).tolist(), "roll": rolls[:, 1].round(6).tolist(),
            "settled_roll_deg": float(np.degrees(settled.mean())),
            "sigma_names": s["names"], "sigma_t": s["t"][::10].round(3).tolist(),
            "sigma_d": s["sigma_d"][::10].round(5).tolist(),
            "largest_sigma_change": float(np.abs(s["sigma_d"] - s["sigma_0"]).max()),
            "log": str(log), "wall_s": summary["wall_s"],
            "picture": str(log.with_suffix(".png")), "picture_made_by": summary["picture"]}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    by = {r["run"]: r for r in results}
    stiff, level, per_leg = (by[k]["settled_roll_deg"] for k in ("stiff", "level", "per-leg"))
    ratio = level / stiff if stiff else float("nan")
    checks = [{"check": "level settles at no more than half the stiff stance's roll",
               "passed": bool(abs(ratio) <= 0.5),
               "measured": f"{level:.2f} against {stiff:.2f} degrees (x{ratio:.2f})"}]
    doc = {"experiment": "fig9", "platform_m": HEIGHT, "rise_at_s": trials[0].params["rise_at"],
           "settled_roll_deg": {k: by[k]["settled_roll_deg"] for k in RUNS},
           "per_leg_largest_sigma_change": by["per-leg"]["largest_sigma_change"],
           "checks": checks, "runs": results}
    (out / "fig9.json").write_text(json.dumps(doc, indent=2) + "\n")
    with open(out / "fig9.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t"] + [f"roll_deg[{k}]" for k in RUNS])
        n = min(len(by[k]["roll"]) for k in RUNS)
        for i in range(n):
            w.writerow([by["stiff"]["roll_t"][i]]
                       + [f"{np.degrees(by[k]['roll'][i]):.4f}" for k in RUNS])
    plot(out / "fig9.png", by, trials[0].params["rise_at"])
    return {"experiment": "fig9", "checks": checks, "passed": checks[0]["passed"],
            "settled_roll_deg": doc["settled_roll_deg"],
            "per_leg_largest_sigma_change": doc["per_leg_largest_sigma_change"],
            "files": [str(out / f) for f in ("fig9.png", "fig9.json", "fig9.csv")]
            + [by[k]["picture"] for k in RUNS],
            "pictures_made_by": by["level"]["picture_made_by"]}


def plot(path: Path, by: dict, rise_at: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, sharex=True, figsize=(7, 7))
    for k in RUNS:
        ax1.plot(by[k]["roll_t"], np.degrees(by[k]["roll"]), label=k)
    for ax, k in ((ax2, "level"), (ax3, "per-leg")):
        sig = np.array(by[k]["sigma_d"])
        for j, name in enumerate(by[k]["sigma_names"]):
            ax.plot(by[k]["sigma_t"], sig[:, j], label=name)
        ax.set_ylabel(f"sigma_d ({k})")
        ax.legend(fontsize=7, ncol=3, loc="upper left")
    ax1.set_ylabel("body roll, degrees")
    ax1.legend(fontsize=8)
    for ax in (ax1, ax2, ax3):
        ax.axvline(rise_at, color="grey", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
    ax3.set_xlabel(f"t, s (dashed: the left platform starts to rise {HEIGHT * 100:g} cm)")
    ax1.set_title("Fig. 9: anti-compliant hexapod on a rising platform")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
