"""What Figs. 2 and 5 share: a static wave (omega = 0) lying on a smooth floor with no pegs,
pressed on its crests by hands, and the shape parameters' answer.

- **The robot is laid down in its shape** (`initial_joints`): bent into it on the floor, its
  static friction would lock in spring torques that hold sigma_d short of sigma_0 for good.
- **The floor is smooth, mu = 0.05** (the peg board's floor is 0.25). On 0.25 the floor's
  static friction absorbs presses of a few newtons and holds the body wherever a press left it,
  so no shape comes back (docs/experiments.md has the runs).
- **A press** pushes a crest link towards the body's axis (`body.crest_push`), with the force
  given per crest. A moment's presses add to no net force, so the robot bends instead of
  sliding away.

The timeline is the experiment's own clock: t = 0 is SETTLE s after the daemon starts.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.registry import build

from .body import crest_push, link_of_arc
from .trial import Trial
from .session import daemon_run, shape_series

SETTLE = 2.0  # s from the daemon's start to the experiment's t = 0
RAMP = 1.0
FLOOR_FRICTION = 0.05


@dataclass(frozen=True)
class Press:
    arcs: tuple[float, ...]  # arc lengths of the shape (0..2 pi) of the crests pressed
    forces: tuple[float, ...]  # N on each, towards the axis
    start: float  # s, experiment clock
    end: float


def run_pressing(name: str, controller: str, constants: dict, presses: list[Press],
                 end: float, out: Path, floor_friction: float = FLOOR_FRICTION) -> dict:
    """Run the daemon through the presses; returns the /shape series on the experiment clock,
    the pushes applied and the daemon's summary."""
    ctl = build(controller, constants)
    nominal = ctl.reset(0.0)[0::2]  # the in-plane joints' nominal angles
    n_joints = nominal.size
    pushes = []
    for press in presses:
        for arc, force in zip(press.arcs, press.forces, strict=True):
            pushes.append(crest_push(nominal, link_of_arc(arc, n_joints), force,
                                     SETTLE + press.start, SETTLE + press.end))
    log = out / f"{name}.mcap"
    summary = daemon_run(controller, constants, "free", SETTLE + end - RAMP, log, ramp=RAMP,
                         pushes=pushes, metadata={"experiment": {
                             "name": name, "floor_friction": floor_friction,
                             "settle_s": SETTLE}},
                         world_options={"initial_joints": nominal,
                                        "ground_friction": floor_friction})
    series = shape_series(log)
    series["t"] = series["t"] - SETTLE
    return {"summary": summary, "series": series, "pushes": [vars(p) for p in pushes],
            "log": str(log)}


def window(series: dict, t0: float, t1: float) -> np.ndarray:
    t = series["t"]
    return (t >= t0) & (t <= t1)


def write_series(path_stem: Path, series: dict, checks: list[dict], extra: dict) -> None:
    """results: JSON (checks, pushes, summary) and CSV (the time series)."""
    names = series["names"]
    with open(path_stem.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t"] + [f"sigma_d[{n}]" for n in names] + [f"F_sigma[{n}]" for n in names]
                   + [f"JT_tau_ext[{n}]" for n in names])
        for i, t in enumerate(series["t"]):
            w.writerow([f"{t:.4f}"] + [f"{x:.6g}" for x in series["sigma_d"][i]]
                       + [f"{x:.6g}" for x in series["force"][i]]
                       + [f"{x:.6g}" for x in series["projected"][i]])
    doc = {"checks": checks, "passed": all(c["passed"] for c in checks), **extra}
    path_stem.with_suffix(".json").write_text(json.dumps(doc, indent=2) + "\n")


def check(text: str, passed: bool, measured: str) -> dict:
    return {"check": text, "passed": bool(passed), "measured": measured}


def plot_pressing(path: Path, series: dict, presses: list[Press], params: list[int],
                  title: str, ylabel: str) -> None:
    """sigma_d of `params` and J^T tau_ext against time, the presses shaded (Figs. 2, 5)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    t = series["t"]
    keep = t >= -0.5
    for i in params:
        ax1.plot(t[keep], series["sigma_d"][keep, i], label=series["names"][i])
        ax2.plot(t[keep], series["projected"][keep, i], label=series["names"][i])
    ax1.axhline(series["sigma_0"][-1, params[0]], color="grey", ls="--", lw=0.8)
    for ax in (ax1, ax2):
        for p in presses:
            ax.axvspan(p.start, p.end, color="tab:orange", alpha=0.15)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    ax1.set_ylabel(ylabel)
    ax2.set_ylabel("J^T tau_ext")
    ax2.set_xlabel("t, s (shaded: pressed)")
    ax1.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)



@dataclass(frozen=True)
class PressingExperiment:
    """Figs. 2 and 5: one deterministic run of `controller` through `presses`, judged by
    `judge(series) -> [check]`; the module exposes its `trials`, `run` and `report`."""

    name: str
    controller: str
    constants: dict
    presses: tuple[Press, ...]
    end: float
    plotted: tuple[str, ...]  # parameter names in the figure
    title: str
    ylabel: str
    judge: object  # Callable[[dict], list[dict]]

    def trials(self, opts) -> list[Trial]:
        mu = getattr(opts, "floor_friction", None)
        return [Trial(self.name, self.name,
                      {"floor_friction": FLOOR_FRICTION if mu is None else mu}, str(opts.out),
                      seconds=SETTLE + self.end + RAMP)]

    def run(self, trial: Trial) -> dict:
        out = Path(trial.out)
        r = run_pressing(self.name, self.controller, self.constants, list(self.presses),
                         self.end, out, floor_friction=trial.params["floor_friction"])
        s = r["series"]
        checks = self.judge(s)
        write_series(out / self.name, s, checks, {"pushes": r["pushes"], "summary": r["summary"]})
        plot_pressing(out / f"{self.name}.png", s, list(self.presses),
                      [s["names"].index(n) for n in self.plotted], self.title, self.ylabel)
        return {"key": trial.key, "checks": checks, "log": r["log"]}

    def report(self, trials: list[Trial], results: list[dict], opts) -> dict:
        checks = results[0]["checks"]
        return {"experiment": self.name, "checks": checks,
                "passed": all(c["passed"] for c in checks),
                "files": [str(Path(opts.out) / f"{self.name}.{ext}")
                          for ext in ("png", "json", "csv", "mcap")]}
