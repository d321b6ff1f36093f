"""Benchmark of the planar simulator (issue 4): real-time factor of the 18-module snake.

    python bench/sim_planar.py [--seconds 60] [--seed 1] [--json]

1. Through the bus: `ModuleGroup.cycle()` over python-can's virtual bus to `SimulatedModules`
   answering from a `PlanarBackend` in their own thread (random peg board, lockstep, 100 Hz
   control, 1 kHz physics), the three-window controller closing the loop on the reported
   torques. Real-time factor = simulated time / wall time. The same run also times the
   backend's `step()` calls, so the share of the physics in it is visible.
   Then the same through `sim.inprocess`, the bus the embedded simulator uses: the modules
   answer in the sender's thread, with no simulator thread.
2. Physics only, same process, same commands replayed straight into a fresh backend: the
   real-time factor of the pymunk world and the module motors with no bus, firmware or driver.
3. The daemon's own run, as `sea control --sim pegs:SEED` makes it (lockstep, MCAP log with
   raw frames), and the bare engine: Chipmunk's `space.step` ten times a period on the same
   world, nothing around it. Every figure is also given as its time per period over the bare
   engine's, measured in the same invocation (issue 15: x40 is a ratio of 2.5).
"""

from __future__ import annotations

import argparse
import math
import contextlib
import json
import platform
import time
import uuid

import numpy as np
import pymunk

from controller.registry import build
from sea_modules import ModuleGroup
from sea_modules.bus import open_bus
from sim.signals import POSITION
from sim.inprocess import pair
from sim.planar import PlanarBackend, random_board
from sim.server import SimulatedModules

N, DT = 18, 0.01


def through_the_bus(seconds: float, seed: int, in_process: bool = False) -> tuple[dict, list]:
    be = PlanarBackend(random_board(seed))
    physics = [0.0]
    real_step = be.step

    def timed_step(dt):
        t0 = time.perf_counter()
        real_step(dt)
        physics[0] += time.perf_counter() - t0

    be.step = timed_step
    ctl = build("three-windows")
    commands = []
    if in_process:  # the simulated modules answer in the sender's thread (sim.inprocess)
        host, sim = pair(lambda end: SimulatedModules(end, "snake18", backend=be))
        modules, bus = contextlib.nullcontext(), host
    else:  # a simulator thread on python-can's virtual bus
        bus = f"virtual:bench-{uuid.uuid4().hex[:8]}"
        modules = contextlib.ExitStack()
        modules.enter_context(SimulatedModules(modules.enter_context(open_bus(bus)), "snake18",
                                               backend=be))
    with modules, ModuleGroup(bus, range(1, N + 1), feedback_timeout=1.0) as group:
        group.discover(strict=True)
        group.enable()
        theta = ctl.reset()
        cycles = int(round(seconds / DT))
        t0 = time.perf_counter()
        for k in range(cycles):
            cmd = min(1.0, k / 300) * theta
            commands.append(cmd)
            fb = group.cycle(cmd)
            theta = ctl.step(-fb.torque, DT)
        wall = time.perf_counter() - t0
    if in_process:
        host.shutdown()
    simulated = cycles * DT
    return {"simulated_s": simulated, "wall_s": wall, "rtf": simulated / wall,
            "physics_wall_s": physics[0], "physics_share": physics[0] / wall,
            "rtf_of_physics_in_this_run": simulated / physics[0],
            "cycle_us_mean": wall / cycles * 1e6, "peg_count": len(be.world.pegs),
            "progress_m": be.progress(2 * math.pi, 3.0).progress_m}, commands


def physics_only(commands: list, seed: int) -> dict:
    be = PlanarBackend(random_board(seed))
    t0 = time.perf_counter()
    for cmd in commands:
        be.command(np.full(N, POSITION), cmd, np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
        be.step(DT)
    wall = time.perf_counter() - t0
    simulated = len(commands) * DT
    return {"simulated_s": simulated, "wall_s": wall, "rtf": simulated / wall,
            "step_us_mean": wall / len(commands) * 1e6}


def bare_engine(periods: int, seed: int) -> dict:
    """Chipmunk alone: ten 1 ms steps a period of the same board's world, motors frozen."""
    space = PlanarBackend(random_board(seed)).world.space
    t0 = time.perf_counter()
    for _ in range(periods * 10):
        space.step(DT / 10)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "period_us": wall / periods * 1e6}


def daemon_run(seconds: float, seed: int) -> dict:
    """`sea control --sim pegs:SEED --duration SECONDS --log ...` (the ramps are included)."""
    import tempfile

    from tools.daemon.session import Session, run_session
    with tempfile.TemporaryDirectory() as folder:
        s = run_session(Session(build("three-windows"), sim=f"pegs:{seed}", duration=seconds,
                                ramp=2.0, log=f"{folder}/run.mcap"))
    simulated = s["simulated_or_run_time_s"]
    return {"simulated_s": simulated, "wall_s": s["wall_s"], "rtf": simulated / s["wall_s"],
            "period_us": s["wall_s"] / simulated * DT * 1e6}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated time")
    ap.add_argument("--seed", type=int, default=1, help="random peg board")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    bus, commands = through_the_bus(args.seconds, args.seed)
    inproc, _ = through_the_bus(args.seconds, args.seed, in_process=True)
    result = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                         f"{platform.machine()}, pymunk {pymunk.version}",
              "target_rtf": 30.0, "through_the_bus": bus, "through_the_in_process_bus": inproc,
              "physics_only": physics_only(commands, args.seed),
              "daemon_run": daemon_run(args.seconds, args.seed),
              "bare_engine": bare_engine(len(commands), args.seed)}
    floor = result["bare_engine"]["period_us"]
    result["over_bare_engine"] = {
        "through_the_bus": bus["cycle_us_mean"] / floor,
        "through_the_in_process_bus": inproc["cycle_us_mean"] / floor,
        "physics_only": result["physics_only"]["step_us_mean"] / floor,
        "daemon_run": result["daemon_run"]["period_us"] / floor}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    p = result["physics_only"]
    print(f"planar snake18, random board seed {args.seed} ({bus['peg_count']} pegs), "
          f"{args.seconds:g} s simulated, 100 Hz control, 1 kHz physics ({result['machine']})")
    print(f"  through the bus: x{bus['rtf']:.1f} real time ({bus['cycle_us_mean']:.0f} us per "
          f"cycle); physics {100 * bus['physics_share']:.0f} % of it (x"
          f"{bus['rtf_of_physics_in_this_run']:.1f} on its own)")
    i = result["through_the_in_process_bus"]
    print(f"  through the in-process bus (sim.inprocess, the embedded simulator's): "
          f"x{i['rtf']:.1f} real time ({i['cycle_us_mean']:.0f} us per cycle); physics "
          f"{100 * i['physics_share']:.0f} % of it")
    print(f"  physics only, same commands: x{p['rtf']:.1f} real time ({p['step_us_mean']:.0f} us "
          f"per 10 ms step)")
    d, r = result["daemon_run"], result["over_bare_engine"]
    print(f"  the daemon's run (sea control --sim, log with raw frames): x{d['rtf']:.1f} real "
          f"time ({d['period_us']:.0f} us per period)")
    print(f"  bare engine (Chipmunk's steps alone): {floor:.0f} us per period, x"
          f"{DT * 1e6 / floor:.0f} real time")
    print("  over the bare engine: " + ", ".join(f"{k.replace('_', ' ')} x{v:.1f}"
                                                 for k, v in r.items()))
    print(f"  target: x{result['target_rtf']:.0f} through the bus")


if __name__ == "__main__":
    main()
