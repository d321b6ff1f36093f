"""`sea control`: the control daemon, on real modules, on an external bus, or on the embedded
simulator.

    sea control --sim pegs:3 --controller three-windows --duration 60 --log run.mcap
    sea control --bus socketcan:can0 --controller my.toml --duration inf --log run.mcap

The daemon:
1. discovers the robot's modules (all must answer);
2. writes their configuration, then enables them;
3. runs `tools.daemon.loop.ControlLoop`;
4. on SIGINT/SIGTERM, or at the end, ramps to the straight pose, disables the modules and
   finishes the log.

Exit code 0 when the run finished or was stopped, 1 when it failed its purpose (a lost module,
a safe stop), 2 for bad usage or configuration, 3 for the environment (a bus that cannot be
opened, modules missing at discovery, a log path that cannot be written). It speaks
systemd's notify protocol when NOTIFY_SOCKET is set (packaging/sea-control.service).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import signal
import sys
import threading
import time

from controller.interface import Controller
from controller.registry import available, build, from_table, parse_toml
from sea_modules.protocol.registers import register as find_register
from sim import worlds
from sim.world.progress import describe

from controller.steering import held, limits_from_table

from ..daemon.commands import default_socket_path
from ..daemon.embedded import Embedded
from . import live
from .bar import run_bar, wanted
from ..daemon.session import Session, default_watchdog_ms, run_session

# the hexapod's default is fig9's hexapod-level: the per-leg hexapod-anti-compliant is unstable
# at its default gains (docs/experiments.md)
DEFAULT_CONTROLLER = {"snake18": "three-windows", "hexapod12": "hexapod-level"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("control", help="run a controller on the modules (real or simulated)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                       parents=[options()])
    p.set_defaults(func=run)


def options() -> argparse.ArgumentParser:
    """`sea control`'s options, as a parent parser (`sea demo` parses its run with it)."""
    p = argparse.ArgumentParser(add_help=False)
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--bus", help="modules on this bus: socketcan:can0, remote:ws://127.0.0.1:P, "
                       "cannelloni:127.0.0.1:P")
    where.add_argument("--sim", metavar="WORLD",
                       help="the embedded simulator's world: " + worlds.describe())
    p.add_argument("--robot", choices=sorted(DEFAULT_CONTROLLER), default="snake18",
                   help="the robot: snake18 (18-module snake) or hexapod12 (default snake18)")
    p.add_argument("--controller", default=None,
                   help=f"a name ({', '.join(available())}) or a TOML file")
    p.add_argument("--rate", type=float, default=100.0, help="control rate, Hz")
    p.add_argument("--duration", type=float, default=10.0,
                   help="seconds of control after the ramp-in ('inf': until stopped)")
    p.add_argument("--ramp", type=float, default=2.0, help="ramp in and out, s")
    clock = p.add_mutually_exclusive_group()
    clock.add_argument("--realtime", action="store_true",
                       help="run the loop on the wall clock (with --sim, the simulator too). "
                            "With --bus and neither flag, the modules' clock register decides: "
                            "lockstep for `sea sim` in lockstep, realtime for hardware")
    clock.add_argument("--lockstep", action="store_true",
                       help="with --bus: treat the modules as a lockstep simulator (wait for "
                            "each cycle's feedback), whatever they announce")
    p.add_argument("--lost-after", type=int, default=None,
                   help="cycles without usable feedback that make a module lost (default: as "
                        "long as the modules' watchdog, at least 3: 5 at 100 Hz)")
    p.add_argument("--max-overrun-fraction", type=float, default=0.05, metavar="F",
                   help="the run fails (exit 1) when it skipped more than this fraction of its "
                        "periods, or lacked usable feedback for more than this fraction of "
                        "its module-cycles (0.05)")
    p.add_argument("--watchdog-ms", type=float, default=None,
                   help="the modules' watchdog (default: 50 ms or 5 periods, the longer)")
    p.add_argument("--set", action="append", default=[], metavar="REGISTER=VALUE",
                   help="write a register on every module before enabling (repeatable; "
                        "over the controller TOML's [registers] table)")
    p.add_argument("--fault", action="append", default=[],
                   metavar="KIND:NODES[:VALUE][@START[-END]]",
                   help="with --sim: inject a fault in the embedded modules, as `sea sim --fault` "
                        "(docs/safety.md); repeatable")
    p.add_argument("--fault-seed", type=int, default=0, help="seed of the faults' randomness")
    p.add_argument("--log", metavar="FILE.mcap",
                   help="write an MCAP log; {time} in the name becomes the UTC start time, so "
                        "a restarted daemon does not overwrite the last run's log")
    p.add_argument("--no-can-log", action="store_true", help="leave raw frames out of the log")
    p.add_argument("--can-frames", action="store_true",
                   help="also log each raw frame as a /can/frame message with its fields "
                        "decoded (Foxglove's Raw Messages and Plot panels show them; about 30 "
                        "messages a cycle)")
    live.add_options(p)
    _steering_options(p)
    _imu_options(p)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none unless standard error is a terminal)")
    return p


def _steering_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--command-socket", nargs="?", const=default_socket_path(), default=None,
                   metavar="PATH",
                   help="take steering commands (kappa, omega, amplitude, eta; the hexapod's "
                        "height and roll) on a Unix socket, owner-only (`sea steer`, "
                        f"docs/daemon.md, \"Steering\"); PATH defaults to {default_socket_path()}")
    p.add_argument("--heading", type=float, default=None, metavar="DEG",
                   help="hold this heading, degrees from the one the robot started in, "
                        "through the gait's kappa and the estimate from the IMUs (a snake "
                        "gait; docs/controller.md, \"The held heading\"); with "
                        "--command-socket, `sea steer heading=RAD` changes it")
    p.add_argument("--command-sync", type=float, default=None, metavar="PERIOD",
                   help="with --command-socket: wait every PERIOD s of the run's clock for a "
                        "planner's `step` (lockstep planning; docs/daemon.md, \"Steering\")")


def _imu_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("the IMUs (protocol v1.1; docs/estimation.md)")
    g.add_argument("--imu-divider", type=int, default=1, metavar="N",
                   help="IMU frames every N SYNCs from every module that has an IMU (1: every "
                        "cycle; 0: off, and no estimate of the body's heading)")
    g.add_argument("--still", type=float, default=1.0, metavar="S",
                   help="with IMU frames: seconds the robot lies still, disabled, before it is "
                        "enabled, while the estimator calibrates the gyros (1)")
    g.add_argument("--chain", default=None,
                   help="the estimator's kinematic chain: snake18 (the 3-D body, the default "
                        "on a bus) or snake18-planar (the planar world's)")
    g.add_argument("--sim-v1", default="", metavar="NODES",
                   help="with --sim: these modules speak protocol v1.0 (no IMU), e.g. 3,5")
    g.add_argument("--sim-no-imu", default="", metavar="NODES",
                   help="with --sim: these v1.1 modules have no IMU fitted")
    g.add_argument("--imu-seed", type=int, default=0, help="seed of the simulated IMUs' noise")


def node_list(text: str, option: str) -> tuple[int, ...]:
    """`3,5` -> (3, 5); a ValueError names the option and what a list looks like."""
    if not text:
        return ()
    try:
        return tuple(int(n) for n in text.split(","))
    except ValueError:
        raise ValueError(f"{option} {text!r}: node ids separated by commas, e.g. 3,5") from None


def load_controller(spec: str | None, robot: str
                    ) -> tuple[Controller, dict[str, float], dict | None]:
    """The controller, by name or from a TOML file; the module registers to write: the file's
    `[registers]` table (name = value, or a list with one value per module); and its steering
    limits, the `[steering]` table (controller.steering.limits_from_table), or None."""
    name = spec or DEFAULT_CONTROLLER[robot]
    registers: dict = {}
    steering = None
    if name.endswith(".toml"):
        try:
            text = open(name).read()
        except OSError as exc:
            raise ValueError(f"{name}: cannot read it ({exc.strerror})") from None
        table = parse_toml(text, name)
        registers = table.pop("registers", {})
        if not isinstance(registers, dict):
            raise ValueError(f"{name}: registers must be a table ([registers])")
        steering = table.pop("steering", None)
        if steering is not None:
            if not isinstance(steering, dict):
                raise ValueError(f"{name}: steering must be a table ([steering])")
            steering = limits_from_table(steering)
        ctl = from_table(table, name)
    else:
        ctl = build(name)
    if ctl.robot != robot:
        raise ValueError(f"controller {ctl.name!r} is for {ctl.robot}, not {robot}")
    return ctl, registers, steering


def module_registers(from_file: dict, settings: list[str], n_modules: int,
                     watchdog_ms: float) -> dict[str, float | list[float]]:
    """What `sea control` writes before enabling: the watchdog, the TOML's [registers], then
    every --set NAME=VALUE. Each name and value is checked here, before any module is touched:
    a ValueError names the register and what it accepts."""
    values: dict = {}
    for item in settings:
        key, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--set {item!r}: expected REGISTER=VALUE")
        try:
            values[key.strip()] = float(text)
        except ValueError:
            raise ValueError(f"--set {item!r}: {text!r} is not a number") from None
    merged = {**{"watchdog_ms": watchdog_ms}, **from_file, **values}
    for key, value in merged.items():
        try:
            reg = find_register(key)
        except KeyError as exc:
            raise ValueError(exc.args[0]) from None
        if not reg.writable:
            raise ValueError(f"register {key!r} is read-only")
        per = value if isinstance(value, list) else [value]
        if len(per) not in (1, n_modules) or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) for v in per):
            raise ValueError(f"register {key!r}: expected a number or a list of {n_modules}, "
                             f"got {value!r}")
        for v in per:
            reg.check(float(v))
    return merged


def check_timing(args: argparse.Namespace) -> None:
    """A ValueError naming the one option of the run's timing that is out of range."""
    for bad, text in ((not 0 < args.rate < math.inf, f"--rate {args.rate:g}: a positive number "
                       "of Hz"),
                      (not args.duration > 0, f"--duration {args.duration:g}: a positive number "
                       "of seconds ('inf' runs until stopped)"),
                      (not 0 <= args.ramp < math.inf, f"--ramp {args.ramp:g}: a non-negative "
                       "number of seconds"),
                      (args.lost_after is not None and args.lost_after < 1,
                       f"--lost-after {args.lost_after}: 1 or more cycles")):
        if bad:
            raise ValueError(text)


def run(args: argparse.Namespace) -> int:
    check_timing(args)
    if not 0 <= args.max_overrun_fraction <= 1:
        raise ValueError("--max-overrun-fraction is a fraction, 0 to 1")
    if args.watchdog_ms is not None and not 0 < args.watchdog_ms < math.inf:
        raise ValueError(f"--watchdog-ms {args.watchdog_ms:g}: the modules' watchdog must be a "
                         "positive number of milliseconds (the daemon never runs them without "
                         "one)")
    if args.fault and not args.sim:
        raise ValueError("--fault is for the embedded simulator (--sim); `sea sim --fault` "
                         "injects faults in simulated modules on a bus")
    from sim.module.faults import parse_fault
    faults = [parse_fault(text) for text in args.fault]
    controller, file_registers, steering = load_controller(args.controller, args.robot)
    if args.heading is not None:
        if not math.isfinite(args.heading):
            raise ValueError(f"--heading {args.heading:g}: a finite number of degrees")
        if args.imu_divider == 0:
            raise ValueError("--heading steers by the estimate from the IMUs: it needs their "
                             "frames (--imu-divider 1 or more, not 0)")
        controller = held(controller, math.radians(args.heading), steering)
    if args.log:
        args.log = args.log.replace("{time}", time.strftime("%Y%m%dT%H%M%SZ", time.gmtime()))
    watchdog = args.watchdog_ms if args.watchdog_ms is not None else default_watchdog_ms(args.rate)
    if (args.sim_v1 or args.sim_no_imu) and not args.sim:
        raise ValueError("--sim-v1 and --sim-no-imu are for the embedded simulator (--sim)")
    if args.imu_divider < 0 or not args.still >= 0:
        raise ValueError("--imu-divider is 0 or more, --still a non-negative number of seconds")
    sim = Embedded(args.sim, faults=faults, fault_seed=args.fault_seed,
                   v1_nodes=node_list(args.sim_v1, "--sim-v1"),
                   imu_less=node_list(args.sim_no_imu, "--sim-no-imu"),
                   imu_seed=args.imu_seed) if args.sim else None
    session = Session(controller, args.robot, sim=sim, bus=args.bus, rate=args.rate,
                      duration=args.duration, ramp=args.ramp, realtime=args.realtime,
                      lockstep=args.lockstep, lost_after=args.lost_after,
                      max_overrun_fraction=args.max_overrun_fraction,
                      registers=module_registers(file_registers, args.set,
                                                 controller.n_joints, watchdog),
                      log=args.log, can_log=not args.no_can_log, live=live.address(args),
                      can_frames=args.can_frames, command_socket=args.command_socket,
                      command_sync=args.command_sync, steering=steering,
                      imu_divider=args.imu_divider, still=args.still, chain=args.chain)
    if args.command_socket:
        print(f"sea control: steering commands on {args.command_socket} (sea steer --socket "
              f"{shlex.quote(args.command_socket)} kappa=0.2)", file=sys.stderr, flush=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with run_bar(args.duration + 2 * args.ramp, wanted(args.quiet), "control"):
        summary = run_session(session, stop, hooks=getattr(args, "hooks", None))
    args.summary = summary  # for a caller that parsed its run with options() (sea demo)
    if args.json:
        print(json.dumps(summary))
    else:
        _print(summary, getattr(args, "prog", "control"))
    return summary["exit"]


def _counts(counts: dict) -> str:
    """{"busoff": 1, "drop": 3} as "busoff 1, drop 3"."""
    return ", ".join(f"{k} {v}" for k, v in counts.items())


def _print(s: dict, prog: str = "control") -> None:
    if "loop" not in s:  # it never started: the reason is the whole story
        print(f"sea {prog}: {s['reason']}", file=sys.stderr)
        return
    loop = s["loop"]
    control = s["control_time_s"] - s["ramp_s"]
    when = (f"after {control:.2f} s of control ({s['simulated_or_run_time_s']:.2f} s with the "
            f"{s['ramp_s']:g} s ramps in and out" if control > 0 else
            f"during the {s['ramp_s']:g} s ramp in, {s['simulated_or_run_time_s']:.2f} s into "
            "the run (no control yet")
    print(f"sea {prog}: {s['reason']} {when}, {s['wall_s']:.1f} s wall, {s['mode']}), "
          f"{s['controller']} on {s['robot']}")
    if "cycles" in s:
        print("  " + describe(s))
    ex = loop["execution_us_p50"]
    print(f"  loop: {loop['cycles']} cycles, execution p50 {ex:.0f} us" if ex is not None else
          f"  loop: {loop['cycles']} cycles", end="")
    if loop["lateness_us_p50"] is not None:
        print(f", lateness p50 {loop['lateness_us_p50']:.0f} us p99 "
              f"{loop['lateness_us_p99']:.0f} us", end="")
    print(f", overruns {loop['overruns']}, missing feedback {loop['missing_feedback']}")
    if loop["limited"] or loop["implausible"]:
        print(f"  host limits: {loop['limited']} setpoints clamped, {loop['implausible']} "
              "implausible torques not used")
    if s.get("faults"):
        print(f"  faults injected: {_counts(s['faults'])}; frames lost: "
              f"{_counts(s.get('frames_lost', {})) or 'none'}")
    imu = s.get("imu")
    if imu and imu["lacking"]:  # said where it matters: a module runs without its IMU
        print("  without an IMU: " + ", ".join(f"node {n} ({why})"
                                              for n, why in imu["lacking"].items()))
    if s["log"]:
        print(f"  log: {s['log']}")


