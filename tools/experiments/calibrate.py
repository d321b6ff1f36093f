"""calibrate: the friction offset F_offset of section VI, by the paper's procedure.

"The magnitude of F_offset was selected so that the mechanism maintained its nominal shape
during unconstrained locomotion." For each compliant controller of Fig. 10:
1. **Measure.** Run it on the ground with no pegs (`--sim free`) with its shape held at the
   nominal one: the DMP controllers with no compliant parameter, "CPG with force" as the plain
   CPG (the same oscillators without the force). Average the amplitude force J^T tau_ext over
   the compliant parameters and over whole cycles after the first (the ramp-in and one cycle
   left out).
   That mean is what the ground's friction alone pushes on the shape; F_offset is set to it,
   one number per controller, the same for all its parameters (the windows travel over every
   joint, so none is special).
2. **Check.** Run the compliant controller with that F_offset over the same ground and report
   how far the mean sigma_d stays from sigma_0 (the "maintained its nominal shape").

`sea experiment calibrate` writes the offsets to tools/experiments/friction_offsets.json (the
file fig10 reads) and the evidence next to the other results. Nothing in it depends on a peg
board or seed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from controller.registry import build

from .trial import Trial
from .session import daemon_run, shape_series

CONTROLLERS = ("single-amplitude", "three-windows", "six-windows", "nine-windows", "cpg-force")
OFFSETS = Path(__file__).with_name("friction_offsets.json")
RAMP = 2.0
CYCLES = 8  # whole cycles measured, after the first


def held(controller: str) -> tuple[str, dict]:
    """The same wave with its shape held at the nominal one (no compliance)."""
    return ("cpg", {}) if controller == "cpg-force" else (controller, {"compliant": []})


def compliant_mask(controller: str) -> np.ndarray:
    """Which of the controller's parameters the offset acts on: its compliant ones (every
    amplitude of the CPG with force)."""
    ctl = build(controller)
    dynamics = ctl.dynamics
    if dynamics is None:
        return np.ones(len(ctl.names), dtype=bool)
    return np.asarray(dynamics.compliant, dtype=bool)


def trials(opts) -> list[Trial]:
    cycles = opts.cycles or CYCLES
    return [Trial("calibrate", c, {"controller": c, "cycles": cycles}, str(opts.out),
                  seconds=_span(1.0, cycles)[1] + RAMP) for c in CONTROLLERS]


def _span(omega: float, cycles: int) -> tuple[float, float]:
    period = 2 * math.pi / omega
    return RAMP + period, RAMP + period * (1 + cycles)


def run(trial: Trial) -> dict:
    out = Path(trial.out) / "logs"
    c, cycles = trial.params["controller"], trial.params["cycles"]
    name, constants = held(c)
    omega = 1.0
    t0, t1 = _span(omega, cycles)
    log = out / f"{c}-held.mcap"
    daemon_run(name, constants, "free", t1 - RAMP, log, ramp=RAMP)
    s = shape_series(log)
    keep = (s["t"] >= t0) & (s["t"] < t1)
    per_param = s["projected"][keep].mean(axis=0)
    mask = compliant_mask(c)
    offset = float(per_param[mask].mean())
    check_log = out / f"{c}-compliant.mcap"
    daemon_run(c, {"friction_offset": offset}, "free", t1 - RAMP, check_log, ramp=RAMP)
    s2 = shape_series(check_log)
    keep2 = (s2["t"] >= t0) & (s2["t"] < t1)
    dev = (s2["sigma_d"][keep2] - s2["sigma_0"][keep2])[:, mask]
    scale = np.abs(s2["sigma_0"][keep2][:, mask]).mean()
    s3_dev = None
    if offset != 0.0:  # the same run without the offset: what the offset is for
        plain_log = out / f"{c}-no-offset.mcap"
        daemon_run(c, {}, "free", t1 - RAMP, plain_log, ramp=RAMP)
        s3 = shape_series(plain_log)
        keep3 = (s3["t"] >= t0) & (s3["t"] < t1)
        s3_dev = float((s3["sigma_d"][keep3] - s3["sigma_0"][keep3])[:, mask].mean() / scale)
    return {"controller": c, "friction_offset": offset,
            "per_parameter_mean": per_param.round(6).tolist(),
            "window_s": [round(t0, 3), round(t1, 3)],
            "mean_sigma_deviation_with_offset": float(dev.mean() / scale),
            "mean_abs_sigma_deviation_with_offset": float(np.abs(dev).mean() / scale),
            "mean_sigma_deviation_without_offset": s3_dev}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    offsets = {r["controller"]: round(r["friction_offset"], 6) for r in results}
    doc = {"how": "sea experiment calibrate (tools/experiments/calibrate.py): the mean of "
                  "J^T tau_ext with the nominal shape held, on the ground with no pegs",
           "cycles": trials[0].params["cycles"], "friction_offset": offsets}
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibrate.json").write_text(json.dumps({**doc, "runs": results}, indent=2) + "\n")
    if opts.write:
        OFFSETS.write_text(json.dumps(doc, indent=2) + "\n")
    return {"experiment": "calibrate", "friction_offset": offsets, "runs": results,
            "written": str(OFFSETS) if opts.write else None,
            "files": [str(out / "calibrate.json")]}


def load_offsets() -> dict[str, float]:
    """The calibrated F_offset per controller (friction_offsets.json)."""
    try:
        return json.loads(OFFSETS.read_text())["friction_offset"]
    except FileNotFoundError:
        raise ValueError(f"{OFFSETS} is missing: run `sea experiment calibrate --write`") from None


def lines(report: dict) -> list[str]:
    """The offsets and what they do, as `sea experiment calibrate` prints them."""
    out = []
    for r in report["runs"]:
        without = r["mean_sigma_deviation_without_offset"]
        out.append(f"{r['controller']:17s} F_offset {r['friction_offset']:+.4f}; mean sigma_d "
                   f"- sigma_0 with it {100 * r['mean_sigma_deviation_with_offset']:+.1f} % of "
                   f"sigma_0" + (f", without {100 * without:+.1f} %" if without is not None
                                 else ""))
    if report["written"]:
        out.append(f"wrote {report['written']}")
    return out
