"""What the IMU frames and the estimate cost a control cycle (protocol v1.1; docs/estimation.md):
the daemon's lockstep run with every module's IMU on (36 more frames a cycle, encoded, carried
and decoded; the MPU-6000 errors drawn; the estimate made and logged) against the same run with
them off, in interleaved pairs, for each family of worlds:

    python bench/imu_cost.py [--pairs 5] [--seconds 20] [--json]

A run is `sea control --sim WORLD --duration SECONDS --log FILE` in process (the ramps and the
log as the daemon writes them; with the IMU, its still second before the run, whose cycles
count with the others). A cycle's wall time is the run's wall time over its cycles; the two settings
alternate, so that a drift of the machine falls on both alike. Beside them, the estimator's
update alone (controller.estimation) on the same machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from controller.estimation import ChassisEstimator, chain
from overlap_pairs import daemon_summary

FAMILIES = {"planar": ("pegs:1", "snake18", "obstacle-aided"),
            "mujoco snake": ("rocks:1", "snake18", "caterpillar"),
            "mujoco hexapod": ("platform", "hexapod12", "hexapod-level")}


def run(world: str, robot: str, controller: str, seconds: float, divider: int) -> float:
    """One daemon run's wall time per cycle, s: control, the ramps, the pose's, and with the
    IMU the still phase's (SYNCs with IMU samples: the same frames, the estimator's start)."""
    s = daemon_summary(world, robot, controller, seconds, imu_divider=divider)
    cycles = s["loop"]["cycles"] + int(round(2 * 2.0 * 100)) + 1 + (100 if divider else 0)
    return s["wall_s"] / cycles


def estimator_update(n: int = 3000) -> float:
    """The estimator's update alone, s (18 modules, a planar wave, the IMU's samples)."""
    est = ChassisEstimator(chain("snake18-planar"))
    rng = np.random.default_rng(0)
    up = np.tile([0.0, 0.0, 9.81], (18, 1))
    for _ in range(20):
        est.calibrate(rng.normal(0, 1e-3, (18, 3)), up + rng.normal(0, 0.04, (18, 3)),
                      np.ones(18, bool))
    est.start(np.zeros(18))
    q, fresh = np.zeros(18), np.ones(18, bool)
    samples = [(rng.normal(0, 0.3, (18, 3)), up + rng.normal(0, 0.5, (18, 3))) for _ in range(n)]
    t0 = time.perf_counter()
    for k, (g, a) in enumerate(samples):
        q[0::2] = 0.5 * np.sin(0.01 * k + np.arange(9))
        est.update(q, g, a, fresh, 0.01)
    return (time.perf_counter() - t0) / n


def pairs(family: str, n: int, seconds: float) -> dict:
    world, robot, controller = FAMILIES[family]
    on, off = [], []
    for i in range(n):
        for divider in ((1, 0) if i % 2 == 0 else (0, 1)):
            (on if divider else off).append(run(world, robot, controller, seconds, divider))
    ratios = [a / b for a, b in zip(on, off)]
    return {"world": world, "robot": robot, "controller": controller, "pairs": n,
            "cycle_us_imu_on_median": 1e6 * statistics.median(on),
            "cycle_us_imu_off_median": 1e6 * statistics.median(off),
            "ratio_median": statistics.median(ratios), "ratios": ratios}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds of control")
    ap.add_argument("--families", default=",".join(FAMILIES),
                    help=f"comma-separated, of {', '.join(FAMILIES)}")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {"estimator_update_us": 1e6 * estimator_update()}
    out.update({f: pairs(f, args.pairs, args.seconds) for f in args.families.split(",")})
    if args.json:
        print(json.dumps(out))
        return
    print(f"the estimator's update alone: {out['estimator_update_us']:.0f} us")
    for f in args.families.split(","):
        r = out[f]
        print(f"{f} ({r['world']}, {r['controller']}): a cycle {r['cycle_us_imu_on_median']:.0f} "
              f"us with the IMU frames and the estimate, {r['cycle_us_imu_off_median']:.0f} us "
              f"without: x{r['ratio_median']:.2f} (median of {r['pairs']} pairs)")


if __name__ == "__main__":
    main()
