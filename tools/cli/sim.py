"""`sea sim`: serve a robot's simulated modules on a bus until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading

from sea_modules.bus import open_bus
from sea_modules.cannelloni import CannelloniServer, PeerClosed
from sea_modules.protocol import MAX_NODE
from sim.module.faults import parse_fault
from sim import worlds
from sim.world.progress import describe
from sim.world.robots import ROBOTS
from sim.bus.server import MODES, SimulatedModules

from ..daemon.embedded import standing_pose
from ..logs.live_view import live_banner
from ..logs.run_log import McapLog
from ..logs.world_feed import SimFeed
from .control import node_list
from . import live
from .pictures import write_pictures


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="serve simulated SEA modules on a bus",
                       description=__doc__)
    p.add_argument("--bus", required=True,
                   help="bus spec: virtual:NAME, socketcan:vcan0, remote:ws://127.0.0.1:PORT, "
                   "cannelloni-server:127.0.0.1:PORT (0: any free port)")
    p.add_argument("--robot", choices=sorted(ROBOTS), default="snake18",
                   help="the robot to simulate (default snake18)")
    p.add_argument("--mode", choices=MODES, default="lockstep",
                   help="lockstep: one control period of physics per SYNC, announced in the "
                        "modules' clock register (sea control follows it); realtime: the wall "
                        "clock")
    p.add_argument("--rate", type=float, default=100.0,
                   help="control rate in Hz (lockstep advances 1/rate per SYNC)")
    p.add_argument("--physics-dt", type=float, default=0.001, help="physics step, s")
    p.add_argument("--first-node", type=int, default=1, help="node id of module 0 (the head)")
    p.add_argument("--world", default=None,
                   help="the world behind the modules: " + worlds.describe() + ". Default: "
                        "ideal")
    p.add_argument("--push", action="append", default=[], metavar="LINK:FX,FY:START-END[:link]",
                   help="push planar link LINK (0 = head .. 9) with force (FX, FY) N from START to "
                        "END s of simulated time, in world axes (or the link's own with :link); "
                        "repeatable")
    p.add_argument("--fault", action="append", default=[],
                   metavar="KIND:NODES[:VALUE][@START[-END]]",
                   help="inject a fault (sim/module/faults.py, docs/safety.md): drop, duplicate, corrupt, "
                        "nosync (VALUE a probability), delay, latesync (VALUE in s), spike "
                        "(VALUE in N m), silent, busoff, stuck, reboot; e.g. drop:3:0.1@2-5, "
                        "reboot:7@4, delay:2:0.015@1-2; repeatable")
    p.add_argument("--fault-seed", type=int, default=0, help="seed of the faults' randomness")
    p.add_argument("--v1", default="", metavar="NODES",
                   help="these modules speak protocol v1.0: no IMU, no v1.1 register (e.g. 3,5)")
    p.add_argument("--no-imu", default="", metavar="NODES",
                   help="these v1.1 modules have no IMU fitted")
    p.add_argument("--imu-seed", type=int, default=0, help="seed of the IMUs' noise")
    p.add_argument("--snapshot", metavar="PNG", help="save a picture of the world on exit")
    p.add_argument("--record", metavar="GIF_OR_PNG",
                   help="record the run: an animated .gif, or a .png strip of moments")
    p.add_argument("--wave-period", type=float, default=2 * math.pi, metavar="S",
                   help="the host's nominal wave period, s, for the progress figures (sampled "
                        "once a period: docs/experiments.md); default 2 pi, omega = 1")
    p.add_argument("--measure-from", type=float, default=0.0, metavar="S",
                   help="simulated time at which the whole periods start (the host's ramp-in "
                        "done); default 0")
    live.add_options(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary on exit")
    p.set_defaults(func=run)


def _stance(robot: str):
    """Where the robot is placed: standing in its default controller's nominal stance (the
    hexapod in eq. 19's, A = 0.5 on every leg), as the daemon places it."""
    from controller.registry import build
    from .control import DEFAULT_CONTROLLER
    return standing_pose(robot, build(DEFAULT_CONTROLLER[robot]))


def parse_push(text: str):
    """`LINK:FX,FY:START-END[:world|:link]` -> Push."""
    from sim.physics.planar.push import Push
    try:
        parts = text.split(":")
        frame = parts.pop() if len(parts) == 4 else "world"
        link, force, window = parts
        fx, fy = (float(v) for v in force.split(","))
        start, end = (float(v) for v in window.split("-"))
        return Push(int(link), (fx, fy), start, end, frame=frame)
    except ValueError:
        raise ValueError(f"--push {text!r}: expected LINK:FX,FY:START-END[:link], e.g. "
                         "4:0,2.5:1-3.5 (world axes) or 4:0,-2:1-3.5:link (the link's axes)") \
            from None


def run(args: argparse.Namespace) -> int:
    try:
        _check(args)
        backend = _world(args)
        faults = [parse_fault(text) for text in args.fault]
        v1, no_imu = node_list(args.v1, "--v1"), node_list(args.no_imu, "--no-imu")
    except ValueError as exc:
        print(f"sea sim: {exc}", file=sys.stderr)
        return 2
    bus = open_bus(args.bus)
    sim = SimulatedModules(bus, args.robot, mode=args.mode, rate=args.rate,
                           physics_dt=args.physics_dt, first_node=args.first_node,
                           backend=backend, faults=faults, fault_seed=args.fault_seed,
                           v1_nodes=v1, imu_less=no_imu, imu_seed=args.imu_seed)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    nodes = sim.nodes

    where = args.bus
    if isinstance(bus, CannelloniServer):  # the port it took (0 asks for any free one)
        where = f"cannelloni-server:{bus.address} (clients: --bus cannelloni:{bus.address})"

    def serving() -> None:  # once the modules have booted: a client may start at once
        print(f"sea sim: serving {len(nodes)} modules ({args.robot}, nodes {nodes.start}-"
              f"{nodes.stop - 1}) on {where}, {args.mode} at {args.rate:g} Hz", flush=True)
    feed = _live_feed(args, sim)
    gone = None
    try:
        sim.run(stop, on_booted=serving, on_step=feed)
    except PeerClosed as exc:  # the hub or the stream went away: a stop, said in a line
        gone = str(exc)
    finally:
        try:
            sim.stop()
        finally:
            bus.shutdown()
            if feed is not None:
                feed.log.close()
    summary = _summary(args, sim, backend)
    if gone is not None:
        summary["stopped_by"] = gone
    if args.json:
        print(json.dumps(summary), flush=True)
    else:
        why = f"{gone}: " if gone else ""
        print(f"sea sim: {why}stopped after {int(sim.firmware.syncs.max())} SYNCs, "
              f"{sim.backend.time:.2f} s simulated, {sim.frames_sent} frames sent", flush=True)
        if "cycles" in summary:
            print("  " + describe(summary), flush=True)
    return 0 if gone is None else 1


def _live_feed(args: argparse.Namespace, sim: SimulatedModules):
    """With --live: the simulated world and its modules' sensing, served as a run's log is
    (tools.logs.world_feed), or None."""
    where = live.address(args)
    if where is None:
        return None
    log = McapLog(None, live=where)
    log.add_scenery(sim.backend.scenery().as_dict(), sim.spec.peak_torque)
    log.start_clock()
    print(f"sea sim: {live_banner(where[0], log.live_port)}", file=sys.stderr, flush=True)
    return SimFeed(log, sim.backend, [f"module {n}" for n in sim.nodes])


def _check(args: argparse.Namespace) -> None:
    if args.world is not None and worlds.kind(args.world).engine not in ("planar", "mujoco"):
        args.world = None  # `--world ideal`: the default, said out loud
    n = ROBOTS[args.robot].n_modules
    if not 1 <= args.first_node <= MAX_NODE + 1 - n:
        raise ValueError(f"--first-node {args.first_node}: nodes must stay within 1..{MAX_NODE}")
    if not args.rate > 0 or not args.physics_dt > 0:
        raise ValueError("--rate and --physics-dt must be positive")
    if not 0 < args.wave_period < math.inf or not args.measure_from >= 0:
        raise ValueError("--wave-period must be positive and finite, --measure-from "
                         "non-negative")
    if args.world is None and (args.push or args.snapshot or args.record):
        raise ValueError("--push, --snapshot and --record need a --world")
    if args.world is None and live.address(args) is not None:
        raise ValueError("--live shows a world: give --world (the ideal joints have none)")


def _world(args: argparse.Namespace):
    """The physics behind the modules: --world's, or None for the ideal joints."""
    if args.world is None:
        return None
    spec, kind = ROBOTS[args.robot], worlds.kind(args.world)
    if kind.engine == "mujoco":  # a snapshot is a picture; no pushes or recordings
        if args.push or args.record:
            raise ValueError("--push and --record are for the planar worlds")
        pose = _stance(args.robot)
        return worlds.build(args.world, spec, args.physics_dt,
                            **({"initial_joints": pose} if pose is not None else {}))
    backend = worlds.build(args.world, spec, args.physics_dt,
                           record_every=max(1, int(round(0.1 * args.rate)))
                           if args.record else 0)
    for text in args.push:
        backend.add_push(parse_push(text))
    return backend


def _summary(args: argparse.Namespace, sim: SimulatedModules, backend) -> dict:
    """What `sea sim` reports on exit, and the pictures it was asked for."""
    summary = {"robot": args.robot, "bus": args.bus, "mode": args.mode,
               "simulated_time": sim.backend.time, "syncs": int(sim.firmware.syncs.max()),
               "frames_sent": sim.frames_sent, "send_errors": sim.send_errors,
               "frames_invalid": sim.firmware.frames_invalid.tolist()}
    if sim.faults is not None:
        summary["faults"] = {k: v for k, v in sim.faults.counts.items() if v}
        summary["frames_lost"] = dict(sim.faults.dropped)
    if backend is None:
        return summary
    summary["world"] = args.world
    summary.update(backend.progress(args.wave_period, args.measure_from).as_dict())
    if worlds.is_3d(args.world):
        if args.snapshot:
            from sim.physics.mujoco.render import picture
            how = picture(backend, args.snapshot)
            print(f"sea sim: snapshot {args.snapshot} ({how})", flush=True)
    else:
        summary["pegs"] = len(backend.world.pegs)
        summary["front_half_outside"] = backend.world.front_half_outside()
        pictures(backend, args)
    return summary


def pictures(backend, args: argparse.Namespace) -> None:
    """Write --snapshot and --record, if asked."""
    import numpy as np

    from sim.physics.planar import render
    path = np.asarray(backend.path)
    if args.snapshot:
        render.snapshot(args.snapshot, backend.world.pegs, backend.frame(), path)
        print(f"sea sim: snapshot {args.snapshot}", flush=True)
    if args.record:
        frames = backend.frames + [backend.frame()]
        write_pictures(args.record, backend.world.pegs, frames, "sim")
