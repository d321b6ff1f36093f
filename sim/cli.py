"""`sea sim`: serve a robot's simulated modules on a bus until SIGINT or SIGTERM."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading

from .robots import ROBOTS
from .server import MODES, SimulatedModules


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="serve simulated SEA modules on a bus",
                       description=__doc__)
    p.add_argument("--bus", required=True,
                   help="bus spec: virtual:NAME, socketcan:vcan0, remote:ws://127.0.0.1:PORT")
    p.add_argument("--robot", choices=sorted(ROBOTS), default="snake18")
    p.add_argument("--mode", choices=MODES, default="lockstep",
                   help="lockstep: one control period of physics per SYNC; realtime: wall clock")
    p.add_argument("--rate", type=float, default=100.0,
                   help="control rate in Hz (lockstep advances 1/rate per SYNC)")
    p.add_argument("--physics-dt", type=float, default=0.001, help="physics step, s")
    p.add_argument("--first-node", type=int, default=1, help="node id of module 0 (the head)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on exit")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    n = ROBOTS[args.robot].n_modules
    if not 1 <= args.first_node <= 128 - n:
        print(f"sea sim: --first-node {args.first_node}: nodes must stay within 1..127",
              file=sys.stderr)
        return 2
    if not args.rate > 0 or not args.physics_dt > 0:
        print("sea sim: --rate and --physics-dt must be positive", file=sys.stderr)
        return 2
    sim = SimulatedModules(args.bus, args.robot, mode=args.mode, rate=args.rate,
                           physics_dt=args.physics_dt, first_node=args.first_node)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    nodes = sim.nodes
    print(f"sea sim: serving {n} modules ({args.robot}, nodes {nodes.start}-{nodes.stop - 1}) "
          f"on {args.bus}, {args.mode} at {args.rate:g} Hz", flush=True)
    try:
        sim.run(stop)
    finally:
        sim.stop()
    summary = {"robot": args.robot, "bus": args.bus, "mode": args.mode,
               "simulated_time": sim.backend.time, "syncs": sim.firmware.syncs,
               "frames_sent": sim.frames_sent, "send_errors": sim.send_errors,
               "frames_invalid": sim.firmware.frames_invalid.tolist()}
    if args.json:
        print(json.dumps(summary), flush=True)
    else:
        print(f"sea sim: stopped after {sim.firmware.syncs} SYNCs, "
              f"{sim.backend.time:.2f} s simulated, {sim.frames_sent} frames sent", flush=True)
    return 0
