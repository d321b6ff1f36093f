"""fig6: torsional compliance on a rock (section IV-C, Fig. 6).

Three twisting windows (eqs. 17 and 18: W = 3, eta = 1.5, omega = 0, psi = pi/6, A = 1), the
twists phi_1..phi_3 compliant through the DMP (`torsional-windows`), and the same shape held
(`compliant = []`). The snake starts cantilevered: its back half on a 12 cm rock, its front
half out over the edge (`--sim rock`). Reported for each: phi_k against time, the modules
touching the rock and the floor, and the settled shape (sigma_d and the centre of mass).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .trial import Trial
from .session import shape_series
from .world3d import run_3d

RUNS = {"compliant": {"omega": 0.0}, "held": {"omega": 0.0, "compliant": []}}
END = 10.0


def trials(opts) -> list[Trial]:
    end = opts.time or END
    return [Trial("fig6", name, {"end": end}, str(opts.out), seconds=end) for name in RUNS]


def _contacts(backend) -> tuple[float, int, int]:
    return backend.time, backend.links_in_contact(), backend.links_in_contact(floor_too=True)


def run(trial: Trial) -> dict:
    end = trial.params["end"]
    log = Path(trial.out) / "logs" / f"{trial.key}.mcap"
    summary, samples, how = run_3d("torsional-windows", RUNS[trial.key], "rock", end - 1.0, log,
                                   sample=_contacts, picture_at=end - 0.2,
                                   view={"azimuth": 90.0, "elevation": -20.0, "distance": 1.4})
    s = shape_series(log)
    samples = np.array(samples)
    settled = samples[samples[:, 0] >= end - 1.0]
    return {"run": trial.key, "names": s["names"], "t": s["t"][::5].round(3).tolist(),
            "sigma_d": s["sigma_d"][::5].round(5).tolist(),
            "settled_sigma": s["sigma_d"][-1].round(4).tolist(),
            "on_rock": float(settled[:, 1].mean()), "touching": float(settled[:, 2].mean()),
            "picture": str(log.with_suffix(".png")), "picture_made_by": how, "log": str(log)}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    by = {r["run"]: r for r in results}
    rows = {k: {"modules_on_the_rock": by[k]["on_rock"], "modules_touching": by[k]["touching"],
                "settled_sigma": dict(zip(by[k]["names"], by[k]["settled_sigma"]))} for k in RUNS}
    (out / "fig6.json").write_text(json.dumps({"experiment": "fig6", "settled": rows,
                                               "runs": results}, indent=2) + "\n")
    names = by["compliant"]["names"]
    with open(out / "fig6.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "t"] + names)
        for k in RUNS:
            for t, row in zip(by[k]["t"], by[k]["sigma_d"]):
                w.writerow([k, t] + row)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for j, n in enumerate(names):
        if n.startswith("phi"):
            ax.plot(by["compliant"]["t"], np.array(by["compliant"]["sigma_d"])[:, j], label=n)
    ax.set_xlabel("t, s")
    ax.set_ylabel("phi_k, rad")
    ax.set_title("Fig. 6: torsional compliance on a rock (held: phi_k = 0)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig6.png", dpi=110)
    plt.close(fig)
    return {"experiment": "fig6", "settled": rows,
            "files": [str(out / f) for f in ("fig6.png", "fig6.json", "fig6.csv")]
            + [by[k]["picture"] for k in RUNS]}
