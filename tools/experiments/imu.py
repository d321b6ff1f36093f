"""imu: the host's estimate of where the body points (controller.estimation, fed by the bus
alone) against the simulator's truth, the same virtual chassis built from the true module
poses (docs/estimation.md).

Each trial is one daemon run with the IMU frames on and the MPU-6000's errors in every module
(sim.module.imu): the truth is sampled every 0.1 s of the run from the world; the estimate is
the log's /chassis. Both yaws count from the heading at the start. Reported per world family:
the yaw error's RMS and worst, and in 3-D the roll's and pitch's, with how far the body turned
and moved; and a picture of estimate against truth for one peg run and one rock run.

The worlds are none that the estimator's constants were looked at on (pegs:1, rocks:2100 and
rocks:2101 were): peg boards 8000.., the 3-D twins' 8100.., rock piles 2400...
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from controller.estimation import virtual_chassis
from controller.estimation.rotations import euler_zyx, wrap
from tools.logs.reader import read_messages

from .session import daemon_run
from .trial import Trial

TRIAL_TIME = 120.0  # s of control
RAMP = 2.0
# family: (world spec with {seed}, first seed, controller); one seed for the bare floors
FAMILIES = {
    "free floor (planar)": ("free", None, "obstacle-aided"),
    "peg boards (planar)": ("pegs:{seed}", 8000, "obstacle-aided"),
    "free floor (3-D)": ("free3d", None, "serpenoid"),
    "peg boards (3-D)": ("pegs3d:{seed}", 8100, "obstacle-aided"),
    "rock piles (3-D)": ("rocks:{seed}", 2400, "caterpillar"),
}
TARGETS = {"yaw_rms_deg": 3.0, "yaw_max_deg": 6.0, "roll_rms_deg": 2.0, "pitch_rms_deg": 2.0}


def trials(opts) -> list[Trial]:
    time = opts.time or TRIAL_TIME
    n = opts.trials or 3
    out = []
    for family, (spec, first, controller) in FAMILIES.items():
        seeds = [None] if first is None else [first + k for k in range(n)]
        for seed in seeds:
            world = spec.format(seed=seed)
            out.append(Trial("imu", world, {"family": family, "world": world, "time": time,
                                            "controller": controller}, str(opts.out),
                             seconds=time + RAMP))
    return out


def _truth(backend, state: dict) -> tuple:
    """(the world's time, the true chassis's roll, pitch, yaw), its x axis's sign kept."""
    rot, _ = virtual_chassis(backend.module_rotations(), backend.module_positions(),
                             state.get("x"))
    state["x"] = rot[:, 0]
    return (backend.time, *euler_zyx(rot))


def run(trial: Trial) -> dict:
    p = trial.params
    log = Path(trial.out) / "logs" / f"{p['world'].replace(':', '-')}.mcap"
    state: dict = {}
    samples: list = []

    def watch(backend):
        samples.append(_truth(backend, state))
        return None

    s = daemon_run(p["controller"], {}, p["world"], p["time"] - RAMP, log, ramp=RAMP,
                   until=watch, imu_divider=1)
    return {**compare(log, samples, s["imu"]), "family": p["family"], "world": p["world"],
            "controller": p["controller"], "log": str(log), "wall_s": s["wall_s"],
            "net_m": s.get("net_m")}


def _unwrap(a: np.ndarray) -> np.ndarray:
    return np.unwrap(np.asarray(a, dtype=float))


def compare(log: Path, samples: list, imu: dict, still: float = 1.0, dt: float = 0.01) -> dict:
    """The estimate in `log` against the truth `samples` ((world time, roll, pitch, yaw)):
    each truth sample beside the estimate made from the same instant (the feedback of the
    control cycle at run time t was sampled at world time still + dt + t), yaws from their
    first values, errors in degrees."""
    est = [(t, m) for _, t, m in read_messages(log, {"/chassis"})]
    if not est or not samples:
        raise ValueError(f"{log}: no estimate or no truth to compare")
    e = np.array([[m["roll"], m["pitch"], m["yaw"]] for _, m in est])
    truth = np.array(samples, dtype=float)
    t_est = np.array([t for t, _ in est]) + still + dt
    out = _errors(t_est, e, truth, still)
    # the second measure: the pairing checked, one cycle either way makes the yaw worse
    out["yaw_rms_deg_one_cycle_early_late"] = [
        _errors(t_est + shift, e, truth, still)["yaw_rms_deg"] for shift in (-dt, dt)]
    out["imu"] = imu
    return out


def _errors(t_est: np.ndarray, e: np.ndarray, truth: np.ndarray, still: float) -> dict:
    """`compare`'s figures for estimates at world times `t_est`."""
    at = np.searchsorted(t_est, truth[:, 0] - 1e-6)
    near = np.abs(t_est[np.minimum(at, len(t_est) - 1)] - truth[:, 0]) < 1e-6
    keep = (at < len(t_est)) & near
    if keep.sum() < 2:
        raise ValueError("the estimate's times do not meet the truth's")
    truth, e = truth[keep], e[at[keep]]
    yaw_true = _unwrap(truth[:, 3])
    yaw_true -= yaw_true[0]
    yaw_est = e[:, 2] - e[0, 2]

    err = np.degrees(np.column_stack([wrap(e[:, 0] - truth[:, 1]), wrap(e[:, 1] - truth[:, 2]),
                                      yaw_est - yaw_true]))
    rms, worst = np.sqrt((err ** 2).mean(axis=0)), np.abs(err).max(axis=0)
    return {"samples": int(keep.sum()), "yaw_rms_deg": float(rms[2]), "yaw_max_deg": float(worst[2]),
            "roll_rms_deg": float(rms[0]), "roll_max_deg": float(worst[0]),
            "pitch_rms_deg": float(rms[1]), "pitch_max_deg": float(worst[1]),
            "yaw_turned_deg": float(np.degrees(np.ptp(yaw_true))),
            "roll_turned_deg": float(np.degrees(np.ptp(_unwrap(truth[:, 1])))),
            "series": {"t": (truth[:, 0] - still).round(3).tolist(),
                       "truth_deg": np.degrees(np.column_stack([truth[:, 1], truth[:, 2],
                                                                yaw_true])).round(3).tolist(),
                       "estimate_deg": np.degrees(np.column_stack([e[:, 0], e[:, 1], yaw_est]))
                       .round(3).tolist()}}


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    table = {}
    for family in FAMILIES:
        rows = [r for r in results if r["family"] == family]
        if not rows:
            continue
        three_d = "3-D" in family
        row = {"runs": len(rows), "worlds": [r["world"] for r in rows],
               "yaw_rms_deg": max(r["yaw_rms_deg"] for r in rows),
               "yaw_max_deg": max(r["yaw_max_deg"] for r in rows),
               "yaw_turned_deg": [round(r["yaw_turned_deg"], 1) for r in rows]}
        if three_d:
            row.update(roll_rms_deg=max(r["roll_rms_deg"] for r in rows),
                       pitch_rms_deg=max(r["pitch_rms_deg"] for r in rows),
                       roll_turned_deg=[round(r["roll_turned_deg"], 1) for r in rows])
        table[family] = row
    checks = [{"check": f"{k.replace('_deg', '').replace('_', ' ')} at most {v:g} deg in every "
                        f"family" + (" (3-D)" if k.startswith(("roll", "pitch")) else ""),
               "measured": ", ".join(f"{f}: {row[k]:.2f}" for f, row in table.items() if k in row),
               "passed": all(row[k] <= v for row in table.values() if k in row)}
              for k, v in TARGETS.items()]
    files = _pictures(results, out)
    slim = [{k: v for k, v in r.items() if k != "series"} for r in results]
    (out / "imu.json").write_text(json.dumps({"experiment": "imu", "table": table,
                                              "checks": checks, "runs": slim}, indent=2) + "\n")
    return {"experiment": "imu", "table": table, "checks": checks,
            "passed": all(c["passed"] for c in checks),
            "files": [str(out / "imu.json")] + files}


def lines(report: dict) -> list[str]:
    """The table as `sea experiment imu` prints it."""
    out = []
    for family, row in report["table"].items():
        tilt = (f"; roll RMS {row['roll_rms_deg']:.2f}, pitch RMS {row['pitch_rms_deg']:.2f}"
                if "roll_rms_deg" in row else "")
        out.append(f"{family:20s} yaw error RMS {row['yaw_rms_deg']:.2f} deg, worst "
                   f"{row['yaw_max_deg']:.2f}{tilt} (the worst of {row['runs']} run(s); the "
                   f"bodies turned {', '.join(f'{v:g}' for v in row['yaw_turned_deg'])} deg)")
    return out


def _pictures(results: list[dict], out: Path) -> list[str]:
    """Estimate against truth over the first peg run and the first rock run."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    files = []
    for family, name in (("peg boards (planar)", "imu-pegs.png"),
                         ("rock piles (3-D)", "imu-rocks.png")):
        run = next((r for r in results if r["family"] == family), None)
        if run is None:
            continue
        s = run["series"]
        t, truth, est = np.array(s["t"]), np.array(s["truth_deg"]), np.array(s["estimate_deg"])
        panels = [2] if "planar" in family else [2, 0, 1]
        fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels) + 0.6),
                                 sharex=True, squeeze=False)
        for ax, k in zip(axes[:, 0], panels):
            label = ("roll (unwrapped)", "pitch", "yaw (from the start)")[k]
            shown_truth, shown_est = truth[:, k], est[:, k]
            if k == 0:  # a body that rolls over crosses +-180: drawn without the jumps
                shown_truth = np.degrees(np.unwrap(np.radians(shown_truth)))
                shown_est = np.degrees(np.unwrap(np.radians(shown_est)))
            ax.plot(t, shown_truth, color="black", lw=2.2, label="truth (the simulator's poses)")
            ax.plot(t, shown_est, color="tab:orange", lw=1.1, label="estimate (the bus alone)")
            ax.set_ylabel(f"{label}, deg")
            ax.grid(alpha=0.3)
            err = est[:, k] - truth[:, k]
            if k < 2:
                err = (err + 180) % 360 - 180
            twin = ax.twinx()
            twin.plot(t, err, color="tab:red", lw=0.7, alpha=0.7)
            twin.set_ylabel("error, deg", color="tab:red")
        axes[0, 0].legend(loc="upper left", fontsize=8)
        axes[0, 0].set_title(f"{run['world']} ({run['controller']}): yaw error RMS "
                             f"{run['yaw_rms_deg']:.2f} deg, worst {run['yaw_max_deg']:.2f}"
                             + (f"; roll RMS {run['roll_rms_deg']:.2f}, pitch RMS "
                                f"{run['pitch_rms_deg']:.2f}" if len(panels) > 1 else ""),
                             fontsize=9)
        axes[-1, 0].set_xlabel("t, s of the run")
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        files.append(str(out / name))
    return files
