"""Benchmark of the 3-D snake in MuJoCo (issue 7), real-time factor.

    python bench/sim_mujoco.py [--seconds 30] [--seed 1] [--json]

1. Through the bus: `ModuleGroup.cycle()` over the in-process bus (`sim.inprocess`, what
   `sea control --sim` uses) to `SimulatedModules` answering from a `MujocoBackend` on the rock
   pile `rocks:SEED` (lockstep, 100 Hz control, 1 kHz physics), the three-window controller
   closing the loop on the reported torques. Real-time factor = simulated time / wall time.
2. Baseline, same process: the same commands replayed straight into a fresh backend (MuJoCo
   and the module motors, no bus, firmware or driver), and bare `mj_step` calls alone.

The hexapod's world is not built yet (issue 7 is in progress), so it has no row.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import mujoco
import numpy as np

from controller.registry import build
from sea_modules import ModuleGroup
from sim.backend import POSITION
from sim.inprocess import pair
from sim.mujoco import MujocoBackend, parse_world_3d
from sim.server import SimulatedModules

N, DT = 18, 0.01


def through_the_bus(seconds: float, seed: int) -> tuple[dict, list]:
    be = MujocoBackend(parse_world_3d(f"rocks:{seed}"))
    ctl = build("three-windows")
    commands = []
    host, sim = pair(lambda end: SimulatedModules(end, "snake18", backend=be, mode="lockstep"))
    with ModuleGroup(host, range(1, N + 1), feedback_timeout=1.0) as group:
        group.discover(strict=True)
        group.enable()
        theta = ctl.reset()
        cycles = int(round(seconds / DT))
        t0 = time.perf_counter()
        for _ in range(cycles):
            commands.append(theta.copy())
            fb = group.cycle(theta)
            theta = ctl.step(-fb.torque, DT)
        wall = time.perf_counter() - t0
    host.shutdown()
    sim.bus.shutdown()
    return {"simulated_s": cycles * DT, "wall_s": wall, "rtf": cycles * DT / wall,
            "cycle_us_mean": wall / cycles * 1e6, "contacts_at_end": int(be.data.ncon),
            "displacement_m": np.round(be.displacement(), 4).tolist()}, commands


def physics_only(commands: list, seed: int) -> dict:
    be = MujocoBackend(parse_world_3d(f"rocks:{seed}"))
    ones = np.ones(N)
    t0 = time.perf_counter()
    for theta in commands:
        be.command(np.full(N, POSITION), theta, 0 * ones, 6 * ones, 7 * ones)
        be.step(DT)
    wall = time.perf_counter() - t0
    steps = 2000
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(be.model, be.data)
    bare = (time.perf_counter() - t0) / steps
    simulated = len(commands) * DT
    return {"rtf": simulated / wall, "step_us_mean": wall / len(commands) * 1e6,
            "mj_step_us": bare * 1e6, "rtf_mj_step_alone": be.physics_dt / bare}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    bus, commands = through_the_bus(args.seconds, args.seed)
    result = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                         f"{platform.machine()}, mujoco {mujoco.__version__}",
              "target_rtf": 10.0, "through_the_bus": bus,
              "physics_only": physics_only(commands, args.seed)}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    p = result["physics_only"]
    print(f"3-D snake18 on rocks:{args.seed}, {args.seconds:g} s simulated, 100 Hz control, "
          f"1 kHz physics ({result['machine']})")
    print(f"  through the in-process bus: x{bus['rtf']:.1f} real time ({bus['cycle_us_mean']:.0f} "
          f"us per cycle)")
    print(f"  physics only, same commands: x{p['rtf']:.1f} ({p['step_us_mean']:.0f} us per 10 ms "
          f"step); bare mj_step {p['mj_step_us']:.1f} us (x{p['rtf_mj_step_alone']:.1f})")
    print(f"  target: x{result['target_rtf']:.0f} through the bus")


if __name__ == "__main__":
    main()
