"""Benchmark of the 3-D snake in MuJoCo (issue 7), real-time factor.

    python bench/sim_mujoco.py [--seconds 30] [--seed 1] [--world WORLD] [--repeats 3] [--json]

1. Through the bus: `ModuleGroup.cycle()` over the in-process bus (`sim.bus.inprocess`, what
   `sea control --sim` uses) to `SimulatedModules` answering from a `MujocoBackend` on the rock
   pile `rocks:SEED` (lockstep, 100 Hz control, 1 kHz physics), the three-window controller
   closing the loop on the reported torques. Real-time factor = simulated time / wall time.
   Then the same with each SYNC's physics overlapping the host (`sim.bus.overlap`), as
   `sea control --sim` runs it. `--world pegs3d:1100` puts the snake on a peg board's 3-D
   twin instead (issue 31), `--contact-time S` hardens its contacts.
2. Baseline, same process: the same commands replayed straight into a fresh backend (MuJoCo
   and the module motors, no bus, firmware or driver), with the compiled substep loop
   (sim/physics/mujoco/_substeps.c) and with the numpy one. Bare `mj_step` is timed call by call
   inside the numpy run, so on exactly the states every path goes through (compiled and numpy
   give the same trajectory bit for bit). Every figure is also given over bare `mj_step`
   (issue 15's targets: x15 for the snake, x30 for the hexapod, through the bus).

3. The same two figures for the hexapod standing on `platform` (the slab rises 3 cm at 4 s)
   under `hexapod-level`, fig9's controller.

Each path runs `--repeats` times, the paths taking turns, and the median of each is reported
(this machine's speed drifts by a third within minutes).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
import types

import mujoco
import numpy as np

from controller.registry import build
from controller.observation import Observation
from sea_modules import ModuleGroup
from sim.module.signals import POSITION
from sim.bus.inprocess import pair
from sim.physics.mujoco import substeps as substeps_module
from sim.physics.mujoco.backend import MujocoBackend
from sim.physics.mujoco.scene import with_contacts
from sim.physics.mujoco.worlds import parse_world_3d
from sim.bus.server import SimulatedModules

N, DT = 18, 0.01


CONTACT_TIME: float | None = None  # --contact-time: the snake's worlds' contacts, harder


def _backend(world: str, robot: str, ctl, compiled: bool = True):
    from sim.world.robots import ROBOTS
    spec = ROBOTS[robot]
    q = ctl.reset(0.0) if robot == "hexapod12" else None  # the hexapod starts standing
    w = parse_world_3d(world)
    if CONTACT_TIME is not None and robot == "snake18":
        w = with_contacts(w, CONTACT_TIME)
    return MujocoBackend(w, spec, initial_joints=q, compiled=compiled), spec.n_modules


def through_the_bus(seconds: float, world: str, robot: str = "snake18",
                    controller: str = "three-windows", overlap: bool = False
                    ) -> tuple[dict, list]:
    """With `overlap`, each SYNC's physics runs while the host goes on (sim.bus.overlap), as the
    daemon's embedded simulator does."""
    ctl = build(controller)
    be, n = _backend(world, robot, ctl)
    commands = []
    host, sim = pair(lambda end: SimulatedModules(end, robot, backend=be, mode="lockstep",
                                                  overlap=overlap))
    be = sim.backend  # read through the overlap's guard
    with ModuleGroup(host, range(1, n + 1), feedback_timeout=1.0) as group:
        group.discover(strict=True)
        group.enable()
        theta = ctl.reset()
        cycles = int(round(seconds / DT))
        t0 = time.perf_counter()
        for _ in range(cycles):
            commands.append(theta.copy())
            fb = group.cycle(theta)
            theta = ctl.step(Observation.of_torque(-fb.torque), DT)
        wall = time.perf_counter() - t0
    host.shutdown()
    return {"simulated_s": cycles * DT, "wall_s": wall, "rtf": cycles * DT / wall,
            "cycle_us_mean": wall / cycles * 1e6, "contacts_at_end": int(be.data.ncon),
            "displacement_m": np.round(be.displacement(), 4).tolist()}, commands


def physics_only(commands: list, world: str, robot: str = "snake18",
                 controller: str = "three-windows", compiled: bool = True) -> dict:
    """The commands replayed into a fresh backend; the numpy run also times each mj_step."""
    be, n = _backend(world, robot, build(controller), compiled)
    ones = np.ones(n)
    engine = [0.0, 0]

    def timed(model, data):
        t = time.perf_counter()
        mujoco.mj_step(model, data)
        engine[0] += time.perf_counter() - t
        engine[1] += 1
    if not compiled:
        substeps_module.mujoco = types.SimpleNamespace(mj_step=timed)
    try:
        t0 = time.perf_counter()
        for theta in commands:
            be.command(np.full(n, POSITION), theta, 0 * ones, 6 * ones, 7 * ones)
            be.step(DT)
        wall = time.perf_counter() - t0
    finally:
        substeps_module.mujoco = mujoco
    simulated = len(commands) * DT
    out = {"wall_s": wall, "rtf": simulated / wall, "step_us_mean": wall / len(commands) * 1e6}
    if not compiled:
        out["mj_step_us"] = engine[0] / engine[1] * 1e6
        out["rtf_mj_step_alone"] = be.physics_dt / (engine[0] / engine[1])
        out["substeps"] = int(round(DT / be.physics_dt))
    return out


def over_bare(bus: dict, overlapped: dict, physics: dict, numpy_physics: dict) -> dict:
    """Each path's time per 10 ms period over the bare mj_steps' of one period (ten at 1 kHz)."""
    floor = numpy_physics["substeps"] * numpy_physics["mj_step_us"]
    return {"through_the_bus": bus["cycle_us_mean"] / floor,
            "through_the_bus_overlapped": overlapped["cycle_us_mean"] / floor,
            "physics_only": physics["step_us_mean"] / floor,
            "physics_only_numpy_substeps": numpy_physics["step_us_mean"] / floor}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--world", help="the snake's 3-D world (rocks:SEED by default), e.g. pegs3d:1100")
    ap.add_argument("--contact-time", type=float, help="the snake's contacts' solref time "
                                                       "constant, s (MuJoCo's 0.02 by default)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each path (median kept)")
    args = ap.parse_args()
    global CONTACT_TIME
    CONTACT_TIME = args.contact_time
    world = args.world or f"rocks:{args.seed}"
    hexa = ("platform", "hexapod12", "hexapod-level")
    runs: dict[str, list[dict]] = {}
    for _ in range(args.repeats):  # the paths take turns: the machine's drift hits them alike
        bus, commands = through_the_bus(args.seconds, world)
        hbus, hcommands = through_the_bus(args.seconds, *hexa)
        for name, run in {
                "through_the_bus": lambda: bus,
                "through_the_bus_overlapped":
                    lambda: through_the_bus(args.seconds, world, overlap=True)[0],
                "hexapod_through_the_bus_overlapped":
                    lambda: through_the_bus(args.seconds, *hexa, overlap=True)[0],
                "physics_only": lambda: physics_only(commands, world),
                "physics_only_numpy_substeps":
                    lambda: physics_only(commands, world, compiled=False),
                "hexapod_through_the_bus": lambda: hbus,
                "hexapod_physics_only": lambda: physics_only(hcommands, *hexa),
                "hexapod_physics_only_numpy_substeps":
                    lambda: physics_only(hcommands, *hexa, compiled=False)}.items():
            runs.setdefault(name, []).append(run())
    m = {name: sorted(r, key=lambda x: x["wall_s"])[len(r) // 2] for name, r in runs.items()}
    result = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                         f"{platform.machine()}, mujoco {mujoco.__version__}",
              "repeats": args.repeats, "target_rtf": 15.0, "through_the_bus": m["through_the_bus"],
              "through_the_bus_overlapped": m["through_the_bus_overlapped"],
              "physics_only": m["physics_only"],
              "physics_only_numpy_substeps": m["physics_only_numpy_substeps"],
              "hexapod": {"target_rtf": 30.0, "through_the_bus": m["hexapod_through_the_bus"],
                          "through_the_bus_overlapped": m["hexapod_through_the_bus_overlapped"],
                          "physics_only": m["hexapod_physics_only"],
                          "physics_only_numpy_substeps":
                              m["hexapod_physics_only_numpy_substeps"]}}
    for r in (result, result["hexapod"]):
        r["over_bare_mj_step"] = over_bare(r["through_the_bus"], r["through_the_bus_overlapped"],
                                           r["physics_only"], r["physics_only_numpy_substeps"])
    bus = result["through_the_bus"]
    if args.json:
        print(json.dumps(result, indent=2))
        return
    p, pn = result["physics_only"], result["physics_only_numpy_substeps"]
    step = "1 kHz" if CONTACT_TIME is None else \
        f"{1 / min(0.001, CONTACT_TIME / 2):g} Hz, contacts {1000 * CONTACT_TIME:g} ms"
    print(f"3-D snake18 on {world}, {args.seconds:g} s simulated, 100 Hz control, "
          f"{step} physics ({result['machine']})")
    o = result["through_the_bus_overlapped"]
    print(f"  through the in-process bus: x{bus['rtf']:.1f} real time ({bus['cycle_us_mean']:.0f} "
          f"us per cycle); overlapped (sim.bus.overlap, the daemon's) x{o['rtf']:.1f} "
          f"({o['cycle_us_mean']:.0f} us)")
    print(f"  physics only, same commands: x{p['rtf']:.1f} ({p['step_us_mean']:.0f} us per 10 ms "
          f"step; numpy substeps x{pn['rtf']:.1f}); bare mj_step {pn['mj_step_us']:.1f} us "
          f"(x{pn['rtf_mj_step_alone']:.1f})")
    hx = result["hexapod"]
    h, hp, hn = hx["through_the_bus"], hx["physics_only"], hx["physics_only_numpy_substeps"]
    print(f"  hexapod12 on platform (hexapod-level): x{h['rtf']:.1f} through the bus "
          f"({h['cycle_us_mean']:.0f} us per cycle), overlapped "
          f"x{hx['through_the_bus_overlapped']['rtf']:.1f}; physics only x{hp['rtf']:.1f} (numpy "
          f"substeps x{hn['rtf']:.1f}); bare mj_step {hn['mj_step_us']:.1f} us")
    for name, r in (("snake", result), ("hexapod", hx)):
        print(f"  {name} over bare mj_step: " + ", ".join(
            f"{k.replace('_', ' ')} x{v:.2f}" for k, v in r["over_bare_mj_step"].items())
            + f" (target x{r['target_rtf']:.0f} real time through the bus)")
    print(f"  medians of {args.repeats} runs each")


if __name__ == "__main__":
    main()
