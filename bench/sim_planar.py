"""Benchmark of the planar simulator (issue 4): real-time factor of the 18-module snake.

    python bench/sim_planar.py [--seconds 60] [--seed 1] [--repeats 3] [--json]

1. Through the bus: `ModuleGroup.cycle()` over python-can's virtual bus to `SimulatedModules`
   answering from a `PlanarBackend` in their own thread (random peg board, lockstep, 100 Hz
   control, 1 kHz physics), the three-window controller closing the loop on the reported
   torques. Real-time factor = simulated time / wall time. The same run also times the
   backend's `step()` calls, so the share of the physics in it is visible.
   Then the same through `sim.bus.inprocess`, the bus the embedded simulator uses: the modules
   answer in the sender's thread, with no simulator thread; and again with each SYNC's
   physics overlapping the host (`sim.bus.overlap`), as the embedded simulator runs it.
2. Physics only, same process, same commands replayed straight into a fresh backend: the
   real-time factor of the pymunk world and the module motors with no bus, firmware or driver,
   with the compiled substep loop (sim/physics/planar/_substeps.c) and with the numpy one.
3. The daemon's own run, as `sea control --sim pegs:SEED` makes it (lockstep), with the MCAP
   log and its raw frames, without a log, and with the log but not overlapped.
4. The bare engine: Chipmunk's own steps, timed one by one inside the numpy physics-only run,
   so on exactly the states every path goes through (the compiled and numpy loops give the same
   trajectory bit for bit). Every figure is also given as its time per period over the bare
   engine's (issue 15: x40 real time is a ratio of 2.5).

This machine's speed drifts by a third within minutes (BENCHMARKS.md, issue 15), so each path
runs `--repeats` times, the paths taking turns, and the median of each is reported.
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
from controller.observation import Observation
from sea_modules import ModuleGroup
from sea_modules.bus import open_bus
from sim.module.signals import POSITION
from sim.bus.inprocess import pair
from sim.physics.planar import PlanarBackend, random_board
from sim.physics.planar import world as world_module
from sim.bus.server import SimulatedModules

N, DT = 18, 0.01


def through_the_bus(seconds: float, seed: int, in_process: bool = False, overlap: bool = False
                    ) -> tuple[dict, list]:
    """`overlap` (in process only): each SYNC's physics runs while the host goes on
    (sim.bus.overlap); the physics is then not timed apart."""
    be = PlanarBackend(random_board(seed))
    physics = [0.0]
    real_step = be.step

    def timed_step(dt):
        t0 = time.perf_counter()
        real_step(dt)
        physics[0] += time.perf_counter() - t0

    if not overlap:
        be.step = timed_step
    ctl = build("three-windows")
    commands = []
    if in_process:  # the simulated modules answer in the sender's thread (sim.bus.inprocess)
        host, sim = pair(lambda end: SimulatedModules(end, "snake18", backend=be,
                                                      overlap=overlap))
        modules, bus = contextlib.nullcontext(), host
        be = sim.backend  # read through the overlap's guard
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
            theta = ctl.step(Observation.of_torque(-fb.torque), DT)
        wall = time.perf_counter() - t0
    if in_process:
        host.shutdown()
    simulated = cycles * DT
    timed = {} if overlap else {"physics_wall_s": physics[0], "physics_share": physics[0] / wall,
                                "rtf_of_physics_in_this_run": simulated / physics[0]}
    return {"simulated_s": simulated, "wall_s": wall, "rtf": simulated / wall, **timed,
            "cycle_us_mean": wall / cycles * 1e6, "peg_count": len(be.world.pegs),
            "progress_m": be.progress(2 * math.pi, 3.0).progress_m}, commands


def physics_only(commands: list, seed: int, compiled: bool = True) -> dict:
    """The commands replayed into a fresh backend. The numpy run also times Chipmunk's own
    steps (`bare_period_us`): the bare engine on this very trajectory."""
    be = PlanarBackend(random_board(seed), compiled=compiled)
    engine = [0.0]
    if not compiled:
        space_step = world_module._SPACE_STEP

        def timed(space, h):
            t = time.perf_counter()
            space_step(space, h)
            engine[0] += time.perf_counter() - t
        world_module._SPACE_STEP = timed
    try:
        t0 = time.perf_counter()
        for cmd in commands:
            be.command(np.full(N, POSITION), cmd, np.zeros(N), np.full(N, 6.0), np.full(N, 7.0))
            be.step(DT)
        wall = time.perf_counter() - t0
    finally:
        if not compiled:
            world_module._SPACE_STEP = space_step
    simulated = len(commands) * DT
    out = {"simulated_s": simulated, "wall_s": wall, "rtf": simulated / wall,
           "step_us_mean": wall / len(commands) * 1e6}
    if not compiled:
        out["bare_period_us"] = engine[0] / len(commands) * 1e6
    return out


def daemon_run(seconds: float, seed: int, log: bool = True, overlap: bool = True) -> dict:
    """`sea control --sim pegs:SEED --duration SECONDS [--log ...]` (the ramps included);
    without `overlap`, each SYNC's physics steps in one piece before the host goes on."""
    import tempfile

    from tools.daemon.embedded import Embedded
    from tools.daemon.session import Session, run_session
    with tempfile.TemporaryDirectory() as folder:
        s = run_session(Session(build("three-windows"), duration=seconds,
                                sim=Embedded(f"pegs:{seed}", overlap=overlap),
                                ramp=2.0, log=f"{folder}/run.mcap" if log else None))
    simulated = s["simulated_or_run_time_s"]
    return {"simulated_s": simulated, "wall_s": s["wall_s"], "rtf": simulated / s["wall_s"],
            "period_us": s["wall_s"] / simulated * DT * 1e6}


def median_run(runs: list[dict]) -> dict:
    """The run with the median wall time (its own figures, not a mix of several runs')."""
    return sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated time")
    ap.add_argument("--seed", type=int, default=1, help="random peg board")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each path (median kept)")
    args = ap.parse_args()
    runs: dict[str, list[dict]] = {}
    for _ in range(args.repeats):  # the paths take turns: the machine's drift hits them alike
        bus, commands = through_the_bus(args.seconds, args.seed)
        paths = {"through_the_bus": lambda: bus,
                 "through_the_in_process_bus":
                     lambda: through_the_bus(args.seconds, args.seed, in_process=True)[0],
                 "through_the_in_process_bus_overlapped":
                     lambda: through_the_bus(args.seconds, args.seed, True, True)[0],
                 "physics_only": lambda: physics_only(commands, args.seed),
                 "physics_only_numpy_substeps":
                     lambda: physics_only(commands, args.seed, compiled=False),
                 "daemon_run": lambda: daemon_run(args.seconds, args.seed),
                 "daemon_run_not_overlapped":
                     lambda: daemon_run(args.seconds, args.seed, overlap=False),
                 "daemon_run_without_log": lambda: daemon_run(args.seconds, args.seed, log=False)}
        for name, run in paths.items():
            runs.setdefault(name, []).append(run())
    result = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                         f"{platform.machine()}, pymunk {pymunk.version}",
              "target_rtf": 40.0, "repeats": args.repeats}
    result.update({name: median_run(r) for name, r in runs.items()})
    bare = float(np.median([r["bare_period_us"] for r in runs["physics_only_numpy_substeps"]]))
    result["bare_engine"] = {"period_us": bare, "timed": "inside the numpy physics-only runs"}
    floor = bare
    per_period = {"through_the_bus": "cycle_us_mean", "through_the_in_process_bus":
                  "cycle_us_mean", "through_the_in_process_bus_overlapped": "cycle_us_mean",
                  "physics_only": "step_us_mean", "daemon_run_not_overlapped": "period_us",
                  "physics_only_numpy_substeps": "step_us_mean", "daemon_run": "period_us",
                  "daemon_run_without_log": "period_us"}
    result["over_bare_engine"] = {name: result[name][key] / floor
                                  for name, key in per_period.items()}
    bus = result["through_the_bus"]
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
    print(f"  through the in-process bus (sim.bus.inprocess, the embedded simulator's): "
          f"x{i['rtf']:.1f} real time ({i['cycle_us_mean']:.0f} us per cycle); physics "
          f"{100 * i['physics_share']:.0f} % of it; overlapped (sim.bus.overlap, the daemon's) "
          f"x{result['through_the_in_process_bus_overlapped']['rtf']:.1f}")
    pn = result["physics_only_numpy_substeps"]
    print(f"  physics only, same commands: x{p['rtf']:.1f} real time ({p['step_us_mean']:.0f} us "
          f"per 10 ms step); with the numpy substeps x{pn['rtf']:.1f} ({pn['step_us_mean']:.0f} "
          f"us)")
    d, dn, r = result["daemon_run"], result["daemon_run_without_log"], result["over_bare_engine"]
    print(f"  the daemon's run (sea control --sim, log with raw frames): x{d['rtf']:.1f} real "
          f"time ({d['period_us']:.0f} us per period); without a log x{dn['rtf']:.1f} "
          f"({dn['period_us']:.0f} us); log, not overlapped "
          f"x{result['daemon_run_not_overlapped']['rtf']:.1f}")
    print(f"  bare engine (Chipmunk's steps alone, on the same trajectory): {floor:.0f} us per "
          f"period, x{DT * 1e6 / floor:.0f} real time")
    print("  over the bare engine: " + ", ".join(f"{k.replace('_', ' ')} x{v:.1f}"
                                                 for k, v in r.items()))
    print(f"  medians of {args.repeats} runs each; target: x{result['target_rtf']:.0f} real "
          f"time through the in-process bus (a ratio of {DT * 1e6 / 40 / floor:.1f} here)")


if __name__ == "__main__":
    main()
