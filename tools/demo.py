"""`sea demo`: 18 simulated SEA modules driven over CAN, with the bus traffic logged.

What it does today (the foundation issue): serve snake18's simulated modules on an in-process
virtual bus, discover them, write their configuration, enable them, drive a travelling sine wave
on the in-plane joints through `ModuleGroup.cycle()` in lockstep, then disable. It writes the
whole bus traffic in candump -L format and prints tracking, spring-torque consistency and loop
figures. The shape-based controller and MCAP logging replace the test wave in later issues.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
import uuid

import can
import numpy as np

from sea_modules import ModuleGroup, Status
from sim.robots import ROBOTS
from sim.server import SimulatedModules


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="drive the embedded simulated snake over CAN, log the bus",
                       description=__doc__)
    p.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    p.add_argument("--rate", type=float, default=100.0, help="control rate, Hz")
    p.add_argument("--amplitude", type=float, default=0.6, help="wave amplitude, rad")
    p.add_argument("--log", default="demo-bus.log", help="candump -L log of every frame")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def test_wave(t: float, n: int, amplitude: float, waves: float = 1.5,
              omega: float = 2 * math.pi * 0.5) -> np.ndarray:
    """A travelling sine on the odd (in-plane) joints, ramped in over the first second."""
    s = np.arange(n) / n
    ramp = min(1.0, t)
    wave = ramp * amplitude * np.sin(2 * math.pi * waves * s - omega * t)
    wave[1::2] = 0.0  # out-of-plane joints stay straight
    return wave


def run(args: argparse.Namespace) -> int:
    if not (args.duration > 0 and args.rate > 0 and 0 <= args.amplitude <= 1.5):
        print("sea demo: --duration and --rate must be positive, --amplitude within 0..1.5",
              file=sys.stderr)
        return 2
    spec = ROBOTS["snake18"]
    channel = f"sea-demo-{uuid.uuid4().hex[:8]}"
    sim = SimulatedModules(f"virtual:{channel}", spec, rate=args.rate).start()
    listener = can.Bus(interface="virtual", channel=channel)
    logfile = open(args.log, "w")
    writer = can.CanutilsLogWriter(logfile, channel="vcan0")
    notifier = can.Notifier(listener, [writer])
    try:
        # lockstep: simulated time waits for the host, so the host waits for the feedback
        # rather than holding a wall-clock deadline the machine's scheduling can miss
        with ModuleGroup(f"virtual:{channel}", spec.nodes, feedback_timeout=1.0) as group:
            found = group.discover(strict=True)
            k = spec.spring_k
            group.configure({"spring_k": k, "watchdog_ms": 50, "torque_limit": spec.peak_torque})
            group.enable()
            steps = int(round(args.duration * args.rate))
            err, torque_err, latency, fresh = [], [], [], 0
            previous = None
            settled = min(args.rate, steps // 2)  # after the ramp-in (or half a short run)
            t_start = time.perf_counter()
            for c in range(steps):
                setpoint = test_wave(c / args.rate, spec.n_modules, args.amplitude)
                fb = group.cycle(setpoint)
                latency.append(fb.latency)
                fresh += int(fb.all_fresh)
                torque_err.append(np.abs(fb.torque - k * fb.deflection).max())
                if previous is not None and c > settled:  # against the last cycle's setpoint
                    err.append(fb.position - previous)
                previous = setpoint
            wall = time.perf_counter() - t_start
            group.disable()
            counters = group.counters()
            limited = int(fb.has(Status.LIMIT).sum())
    finally:
        notifier.stop()
        listener.shutdown()
        logfile.close()
        sim.stop()
    rms = float(np.sqrt(np.mean(np.square(err)))) if err else float("nan")
    summary = {
        "modules": len(found.found), "cycles": steps, "simulated_s": steps / args.rate,
        "wall_s": round(wall, 3), "realtime_factor": round(steps / args.rate / wall, 2),
        "tracking_rms_rad": round(rms, 5),
        "torque_minus_k_deflection_max_nm": round(float(max(torque_err)), 4),
        "cycles_all_fresh": fresh, "missing_feedback": int(counters.missing_feedback.sum()),
        "invalid_frames": counters.invalid_frames, "limit_active_at_end": limited,
        "cycle_latency_us_p50": round(float(np.median(latency)) * 1e6, 1),
        "cycle_latency_us_p99": round(float(np.percentile(latency, 99)) * 1e6, 1),
        "frames_sent": counters.frames_sent, "frames_received": counters.frames_received,
        "log": args.log,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"sea demo: {summary['modules']} modules, {steps} cycles "
              f"({summary['simulated_s']:g} s simulated in {summary['wall_s']:g} s)")
        print(f"  tracking error (one-cycle lag) RMS {rms:.4f} rad; "
              f"|torque - k x deflection| <= {summary['torque_minus_k_deflection_max_nm']} N m")
        print(f"  feedback complete in {fresh}/{steps} cycles; latency p50 "
              f"{summary['cycle_latency_us_p50']} us, p99 {summary['cycle_latency_us_p99']} us")
        print(f"  bus log: {args.log} (python -m cantools decode sea_modules/sea_modules.dbc "
              f"< {args.log})")
    return 0 if summary["missing_feedback"] == 0 else 1
