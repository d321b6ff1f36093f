"""The daemon's run with each SYNC's physics overlapped (sim.bus.overlap) against the same run with
the physics stepped in one piece, in interleaved pairs, for each family of worlds (issue 32,
item 21; docs/simulator.md, "Speed"):

    python bench/overlap_pairs.py [--pairs 10] [--seconds 20] [--json]

A run is `sea control --sim WORLD --duration SECONDS --log FILE` in process (the ramps
included, the log written as the daemon writes it), its speed the simulated time over the wall
time. The two paths alternate, first one then the other, so that a drift of the machine falls
on both alike. Each family reports the median real-time factor of each path, the median of the
pairs' ratios (overlapped over in one piece), and how many pairs the overlap won.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile

from controller.registry import build
from tools.daemon.embedded import Embedded
from tools.daemon.session import Session, run_session

# world family: (world, robot, controller) as the daemon runs them
FAMILIES = {"planar": ("pegs:1", "snake18", "three-windows"),
            "mujoco snake": ("rocks:1", "snake18", "three-windows"),
            "mujoco hexapod": ("platform", "hexapod12", "hexapod-level")}


def daemon_summary(world: str, robot: str, controller: str, seconds: float, *,
                   overlap: bool = True, imu_divider: int = 1) -> dict:
    """One daemon run's summary, its log written (and thrown away) as the daemon writes it."""
    with tempfile.TemporaryDirectory() as folder:
        s = run_session(Session(build(controller), robot=robot, duration=seconds, ramp=2.0,
                                sim=Embedded(world, overlap=overlap),
                                log=f"{folder}/run.mcap", imu_divider=imu_divider))
    assert s["exit"] == 0, s["reason"]
    return s


def run(world: str, robot: str, controller: str, seconds: float, overlap: bool) -> float:
    """One daemon run's real-time factor (the IMU frames off: their still second before the
    run would count in the wall time, not the run's; bench/imu_cost.py measures them)."""
    s = daemon_summary(world, robot, controller, seconds, overlap=overlap, imu_divider=0)
    return s["simulated_or_run_time_s"] / s["wall_s"]


def pairs(family: str, n: int, seconds: float) -> dict:
    world, robot, controller = FAMILIES[family]
    on, off = [], []
    for i in range(n):
        order = (True, False) if i % 2 == 0 else (False, True)
        for overlap in order:
            (on if overlap else off).append(run(world, robot, controller, seconds, overlap))
    ratios = [a / b for a, b in zip(on, off)]
    return {"world": world, "robot": robot, "controller": controller, "pairs": n,
            "rtf_overlapped_median": statistics.median(on),
            "rtf_one_piece_median": statistics.median(off),
            "ratio_median": statistics.median(ratios),
            "overlap_won": sum(r > 1 for r in ratios), "rtf_overlapped": on, "rtf_one_piece": off}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds of control")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {f: pairs(f, args.pairs, args.seconds) for f in args.families.split(",")}
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for f, r in out.items():
        print(f"{f} ({r['world']}, {r['controller']}): overlapped x{r['rtf_overlapped_median']:.1f}"
              f", in one piece x{r['rtf_one_piece_median']:.1f} real time (medians of "
              f"{r['pairs']}); overlapped over one piece x{r['ratio_median']:.2f} (median "
              f"pair), the overlap faster in {r['overlap_won']} of {r['pairs']} pairs")


if __name__ == "__main__":
    main()
