"""goal: a planner drives the snake to a goal across a peg board through the daemon's command
channel (issue 18: shape as the middle layer).

Each trial is a daemon run (`run_session`, the embedded planar simulator in lockstep) with a
command socket synchronised every PLAN_EVERY s (`--command-sync`), and a planner in the same
process that steps it through `tools.daemon.steer_client.SteerClient`, as a planner on the
robot's computer would. The planner is pure pursuit on the heading through kappa. The body's heading is the host's
estimate from the modules' IMUs (the mean axis of the body, docs/estimation.md, which the
daemon's state carries); its position is the centre of mass the run reports (the simulator's
truth standing in for localisation). The bearing error alpha to the goal gives
kappa = -GAIN sin(alpha), clipped to the steering limit (kappa > 0 turns the snake clockwise,
docs/daemon.md, "Steering"). `truth_heading=True` (`drive`) steers by the simulator's
principal axis instead, as the first version did.

Four conditions on the same boards `pegs:SEED+i`, goal GOAL_AHEAD m ahead of the start and
GOAL_SIDE m to one side (alternating by board):
- `open-loop-heading`: nine-windows, never steered (the heading it starts with);
- `steered-open-loop`: the same nine-window shape without compliance, steered;
- `steered-nine-windows`: nine-windows with its compliance, steered;
- `steered-obstacle-aided`: the obstacle-aided gait (docs/controller.md), steered: its
  unjamming turn adds to the planner's kappa.
Reported: success (the centre of mass within REACH of the goal within the time), the time to
the goal from the end of the ramp-in, and the path length of the centre of mass (its 0.5 s
samples at the planner's ticks) to the goal, and over the whole run.
"""

from __future__ import annotations

import csv
import json
import math
import threading
import time
from pathlib import Path

import numpy as np

from controller.estimation.rotations import wrap

from . import physics
from .trial import Trial

CONDITIONS = {"open-loop-heading": ("nine-windows", {}, False),
              "steered-open-loop": ("nine-windows", {"compliant": []}, True),
              "steered-nine-windows": ("nine-windows", {}, True),
              "steered-obstacle-aided": ("obstacle-aided", {}, True)}
SEED, BOARDS, TIME = 1100, 10, 90.0  # fig10's boards
PLAN_EVERY = 0.5  # s of the run between the planner's steps
GOAL_AHEAD, GOAL_SIDE = 0.5, 0.25  # m from the starting centre of mass
REACH = 0.15  # m: the goal is reached within this
GAIN, KAPPA_MAX = 0.6, 0.3


def trials(opts) -> list[Trial]:
    seed = SEED if opts.seed is None else opts.seed
    engine, contact = physics.of(opts), physics.contact_time_of(opts)
    return [Trial("goal", f"{c}/seed{s}", {"condition": c, "seed": s, "side": 1 if i % 2 else -1,
                                           "time": opts.time or TIME, "physics": engine,
                                           "contact_time": contact},
                  str(opts.out),
                  seconds=(opts.time or TIME) + 4.0)
            for i, s in enumerate(range(seed, seed + (opts.trials or BOARDS)))
            for c in CONDITIONS]


def heading(modules: np.ndarray) -> float:
    """The body's heading: its modules' principal axis, pointing from the tail to the head."""
    m = np.asarray(modules, dtype=float)[:, :2]
    centred = m - m.mean(0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    if axis @ (m[0] - m[-1]) < 0:
        axis = -axis
    return float(math.atan2(axis[1], axis[0]))


def pursue(com, body_heading: float, goal) -> tuple[float, float]:
    """(kappa, bearing error alpha) for the pose (centre of mass, heading in rad): pure
    pursuit on the heading."""
    to_goal = np.subtract(goal, com[:2])
    alpha = math.atan2(to_goal[1], to_goal[0]) - body_heading
    alpha = wrap(alpha)
    return float(np.clip(-GAIN * math.sin(alpha), -KAPPA_MAX, KAPPA_MAX)), alpha


def run(trial: Trial) -> dict:
    p = trial.params
    name, constants, steered = CONDITIONS[p["condition"]]
    out = Path(trial.out) / "logs"
    out.mkdir(parents=True, exist_ok=True)
    log = out / f"{p['condition']}-seed{p['seed']}.mcap"
    engine = p.get("physics", "planar")
    result = drive(name, constants, physics.twin(f"pegs:{p['seed']}", engine),
                   (GOAL_AHEAD, p["side"] * GOAL_SIDE), p["time"], log, steered,
                   world_options=physics.world_options(p))
    return {"condition": p["condition"], "seed": p["seed"], "side": p["side"],
            "physics": engine, "contact_time_s": p.get("contact_time"), **result}


def drive(name: str, constants: dict, world: str, offset: tuple[float, float], duration: float,
          log: Path, steered: bool = True, world_options: dict | None = None,
          stop_at_goal: bool = False, truth_heading: bool = False) -> dict:
    """One run of controller `name` on `world` with the planner steering it (or not) to the
    goal at `offset` (m) from the starting centre of mass; its figures. `stop_at_goal`: the run
    makes its safe stop once there (`sea demo --goal`), instead of going on to `duration`."""
    from controller.registry import build
    from tools.daemon.embedded import Embedded
    from tools.daemon.session import Session, run_session
    from tools.daemon.steer_client import SteerClient

    sock = log.with_suffix(".sock")
    session = Session(build(name, constants), sim=Embedded(world, options=world_options or {}),
                      duration=duration, imu_divider=0 if truth_heading else 1,
                      log=str(log), command_socket=str(sock), command_sync=PLAN_EVERY)
    summary: dict = {}
    failed: list[BaseException] = []
    stop = threading.Event()

    def run() -> None:
        try:
            summary.update(run_session(session, stop))
        except BaseException as exc:  # raised here below, with its own message
            failed.append(exc)
    runner = threading.Thread(target=run)
    runner.start()
    try:
        end = time.time() + 60
        while not sock.exists() and time.time() < end and runner.is_alive():
            time.sleep(0.01)
        if not runner.is_alive():  # it failed before it listened
            raise _failure(failed, summary)
        with SteerClient(str(sock), timeout=120) as planner:
            track, reached_at, goal = _plan(planner, offset, steered,
                                            stop.set if stop_at_goal else None, truth_heading)
    finally:
        runner.join(300)
    if failed or summary.get("exit") != 0:
        raise _failure(failed, summary)
    xy = np.array([(x, y) for _, x, y in track])
    ts = np.array([t for t, _, _ in track])
    upto = xy if reached_at is None else xy[ts <= reached_at + 1e-9]
    ramp = session.ramp
    return {"goal": list(goal), "reached": reached_at is not None,
            "time_to_goal_s": None if reached_at is None else round(reached_at - ramp, 2),
            "path_length_m": float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()),
            "path_to_goal_m": (float(np.linalg.norm(np.diff(upto, axis=0), axis=1).sum())
                               if reached_at is not None else None),
            "closest_m": float(min(math.dist(c, goal) for c in xy)),
            "final_distance_m": float(math.dist(xy[-1], goal)), "log": str(log)}


def _plan(planner, offset: tuple[float, float], steered: bool, at_goal=None,
          truth_heading: bool = False):
    """The planner's side of a synchronised run: at each tick, the pose; the goal set at the
    first, `offset` from the centre of mass; kappa by pure pursuit until reached (`steered`),
    then straight on, `at_goal()` called once there. (track [(t, x, y)], reached at or None,
    the goal)."""
    track, reached_at, goal = [], None, None
    state = planner.step()
    while state.get("ok"):
        com, modules = state["pose"]["com"], state["pose"]["modules"]
        if goal is None:
            goal = (com[0] + offset[0], com[1] + offset[1])
        track.append((state["t"], com[0], com[1]))
        if reached_at is None and math.dist(com[:2], goal) < REACH:
            reached_at = state["t"]
            if at_goal is not None:
                at_goal()
        kappa = (pursue(com, _heading_of(state, truth_heading), goal)[0]
                 if steered and reached_at is None else 0.0)
        state = planner.step(kappa=kappa) if steered else planner.step()
    return track, reached_at, goal


def _heading_of(state: dict, truth: bool) -> float:
    """The heading the planner steers by: the host's estimate in the daemon's state, or with
    `truth` the simulator's principal axis."""
    if truth:
        return heading(state["pose"]["modules"])
    if "estimate" not in state:
        raise RuntimeError("the daemon sent no estimate of the heading: its IMU frames are off")
    return float(state["estimate"]["heading"])


def _failure(failed: list[BaseException], summary: dict) -> BaseException:
    """What stopped the run: its exception, or the daemon's reason as an error."""
    if failed:
        return failed[0]
    return RuntimeError(f"the run failed: {summary.get('reason', 'it never started')}")


def report(trials: list[Trial], results: list[dict], opts) -> dict:
    out = Path(opts.out)
    out.mkdir(parents=True, exist_ok=True)
    table = {}
    for c in CONDITIONS:
        rows = sorted((r for r in results if r["condition"] == c), key=lambda r: r["seed"])
        times = [r["time_to_goal_s"] for r in rows if r["reached"]]
        table[c] = {"boards": len(rows), "reached": sum(r["reached"] for r in rows),
                    "success_rate": sum(r["reached"] for r in rows) / max(1, len(rows)),
                    "time_to_goal_median_s": float(np.median(times)) if times else None,
                    "path_length_median_m": float(np.median([r["path_length_m"] for r in rows])),
                    "path_to_goal_median_m": (float(np.median(
                        [r["path_to_goal_m"] for r in rows if r["reached"]])) if times else None),
                    "closest_median_m": float(np.median([r["closest_m"] for r in rows]))}
    doc = {"experiment": "goal", "physics": physics.of(opts),
           "contact_time_s": physics.contact_time_of(opts), "table": table,
           "plan_every_s": PLAN_EVERY,
           "goal": {"ahead_m": GOAL_AHEAD, "side_m": GOAL_SIDE, "reach_m": REACH},
           "trials": results, "files": [str(out / "goal.json"), str(out / "goal.csv")]}
    (out / "goal.json").write_text(json.dumps(doc, indent=2) + "\n")
    with open(out / "goal.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["condition", "seed", "reached", "time_to_goal_s", "path_to_goal_m",
                    "path_length_m", "closest_m", "final_distance_m"])
        for r in results:
            w.writerow([r["condition"], r["seed"], r["reached"], r["time_to_goal_s"],
                        r["path_to_goal_m"] and round(r["path_to_goal_m"], 3),
                        round(r["path_length_m"], 3), round(r["closest_m"], 3),
                        round(r["final_distance_m"], 3)])
    return doc
