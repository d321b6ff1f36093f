"""`sea bus`: look at and act on the modules of a bus.

    sea bus scan --bus SPEC              nodes, states, serials, firmware and protocol versions
    sea bus dump --bus SPEC -o run.log   every frame, in candump -L format (cantools decode reads it)
    sea bus monitor --bus SPEC           live decoded view, a line per frame id (as cansniffer)
    sea bus estop --bus SPEC             latch e-stop on every module
    sea bus clear --bus SPEC [--node N]  clear faults / e-stop (-> DISABLED); default: all
    sea bus config get|set --bus SPEC --node N REGISTER [VALUE]
    sea bus set-id --bus SPEC --serial 0x5EA00003 --node 20
                                         renumber a module, addressed by its serial (DISABLED)
    sea bus hub --port 54701             a virtual bus for other processes, on 127.0.0.1
    sea bus dbc                          the installed DBC's path: cantools decode "$(sea bus dbc)"
    sea bus decode run.log               a candump -L file decoded with it (cantools)
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time

import can

from sea_modules.bus import open_bus
from sea_modules.driver import ConfigError, DriverError, ModuleGroup, StateError
from sea_modules.protocol import REGISTERS, InvalidFrame, Nmt, State
from sea_modules.protocol.frames import classify

from .errors import EnvironmentProblem
from .hub import hub

ALL_NODES = range(1, 128)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bus", help="scan, dump, e-stop, clear, configure modules on a bus",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    bus_sub = p.add_subparsers(dest="bus_command", required=True, metavar="COMMAND")

    def with_bus(name: str, help_: str) -> argparse.ArgumentParser:
        q = bus_sub.add_parser(name, help=help_)
        q.add_argument("--bus", required=True, help="bus spec, e.g. socketcan:can0")
        q.add_argument("--json", action="store_true", help="machine-readable output")
        return q

    q = with_bus("scan", "list the modules that answer")
    q.add_argument("--timeout", type=float, default=0.5, help="listening window, s")
    q.set_defaults(func=scan)

    q = with_bus("dump", "write every frame in candump -L format")
    q.add_argument("-o", "--output", default="-", help="file, or - for standard output")
    q.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    q.add_argument("--count", type=int, default=None, help="stop after N frames")
    q.set_defaults(func=dump)

    q = with_bus("monitor", "live decoded view of the bus, one line per frame id (as cansniffer)")
    q.add_argument("--duration", type=float, default=None, help="stop after S seconds")
    q.add_argument("--count", type=int, default=None, help="stop after N frames")
    q.add_argument("--interval", type=float, default=0.5, help="refresh every S seconds")
    q.set_defaults(func=monitor)

    q = with_bus("estop", "latch e-stop on every module")
    q.set_defaults(func=estop)

    q = with_bus("clear", "clear faults and e-stop (modules go DISABLED, never moving)")
    q.add_argument("--node", type=int, action="append",
                   help="a module to clear (repeatable); default: every module heard")
    q.set_defaults(func=clear)

    _register_admin(bus_sub, with_bus)


def _register_admin(bus_sub, with_bus) -> None:
    """The subcommands that change a module's set-up, and the tools beside the bus."""
    q = with_bus("config", "read or write a configuration register")
    q.add_argument("action", choices=("get", "set"), help="get reads, set writes (DISABLED only)")
    q.add_argument("--node", type=int, action="append", required=True,
                   help="the module's node id (repeatable)")
    q.add_argument("register", choices=[r.name for r in REGISTERS], metavar="REGISTER",
                   help="one of: " + ", ".join(r.name for r in REGISTERS))
    q.add_argument("value", nargs="?", type=float, help="with set: the value, in its unit")
    q.set_defaults(func=config)

    q = with_bus("set-id", "give the module with a serial number a new node id (only while "
                 "it is DISABLED)")
    q.add_argument("--serial", required=True, type=lambda text: int(text, 0),
                   help="the module's serial number (sea bus scan), e.g. 0x5EA00003")
    q.add_argument("--node", required=True, type=int, help="its new node id, 1..127")
    q.add_argument("--force", action="store_true",
                   help="even when another module already answers at that id")
    q.set_defaults(func=set_id)

    q = bus_sub.add_parser("dbc", help="print the path of the installed DBC (protocol v1, nodes "
                           "1..32), for cantools: python -m cantools decode \"$(sea bus dbc)\"")
    q.set_defaults(func=dbc)

    q = bus_sub.add_parser("decode", help="decode a candump -L file (sea bus dump) with the "
                           "installed DBC, as cantools does")
    q.add_argument("file", nargs="?", help="the candump -L file (default: standard input)")
    q.set_defaults(func=decode)
    q = bus_sub.add_parser("hub", help="serve a virtual CAN bus to other processes "
                           "(python-can-remote's websocket server), on 127.0.0.1")
    q.add_argument("--port", type=_port, default=54701,
                   help="TCP port to serve on, 1..65535 (54701); 0 picks a free one")
    q.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1). Any other exposes the bus, "
                        "and so the robot, to that network: nothing on it is authenticated")
    q.add_argument("--channel", default="hub", help="name of the virtual bus behind it")
    q.set_defaults(func=hub)


def dbc(args: argparse.Namespace) -> int:
    from importlib.resources import files
    path = files("sea_modules") / "sea_modules.dbc"
    if not path.is_file():
        raise EnvironmentProblem(f"the DBC is not installed at {path}: reinstall the package")
    print(path)
    return 0


def _port(text: str) -> int:
    port = int(text)
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text}: a TCP port is 0..65535")
    return port


def _emit(args: argparse.Namespace, data, text: str) -> None:
    print(json.dumps(data) if args.json else text, flush=True)


def scan(args: argparse.Namespace) -> int:
    with ModuleGroup(args.bus, ALL_NODES) as group:
        found = group.discover(args.timeout, full=True).found
        rows = []
        for node, hb in found.items():
            try:
                serial = int(group.read(node, "serial_number"))
                fw = int(group.read(node, "firmware_version"))
                version = f"{fw >> 16}.{(fw >> 8) & 0xFF}.{fw & 0xFF}"
            except ConfigError as exc:
                serial, version = None, f"? ({exc})"
            rows.append({"node": node, "state": hb.state.name, "fault": hb.fault.name,
                         "uptime_ms": hb.uptime_ms, "protocol": hb.protocol_version,
                         "serial": serial, "firmware": version})
    lines = [f"{'node':>4}  {'state':<9} {'fault':<17} {'serial':>10}  firmware  protocol"]
    lines += [f"{r['node']:>4}  {r['state']:<9} {r['fault']:<17} "
              f"{r['serial'] if r['serial'] is None else hex(r['serial']):>10}  "
              f"{r['firmware']:<9} {r['protocol']}" for r in rows]
    if not rows:
        raise EnvironmentProblem(f"no module answered on {args.bus} within {args.timeout:g} s: "
                                 "are they powered, and is this their bus?")
    lines.append(f"{len(rows)} module(s)")
    _emit(args, rows, "\n".join(lines))
    return 0


def dump(args: argparse.Namespace) -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    bus = open_bus(args.bus)  # before the file: a bus that cannot open leaves no empty log
    try:
        out = sys.stdout if args.output == "-" else open(args.output, "w")
    except OSError:
        bus.shutdown()
        raise
    writer = can.CanutilsLogWriter(out, channel=args.bus.split(":", 1)[1])
    n, end = 0, None if args.duration is None else time.monotonic() + args.duration
    try:
        while not stop.is_set() and (args.count is None or n < args.count):
            if end is not None and time.monotonic() >= end:
                break
            msg = bus.recv(timeout=0.1)
            if msg is not None:
                writer.on_message_received(msg)
                n += 1
    finally:
        out.flush()
        if out is not sys.stdout:
            out.close()
        bus.shutdown()
    print(f"sea bus dump: {n} frames", file=sys.stderr)
    return 0


def describe_frame(arbitration_id: int, data: bytes) -> tuple[str, str]:
    """(kind and address, decoded fields) of one frame, for people: unknown ids and malformed
    payloads say so rather than raise."""
    hit = classify(arbitration_id)
    if hit is None:
        return f"0x{arbitration_id:03X} ?", f"not protocol v1 ({data.hex() or 'empty'})"
    spec, address = hit
    where = {"node": f" node {address}", "group": f" group {address}"}.get(spec.addressing, "")
    try:
        values = spec.decode(data)
    except InvalidFrame as exc:
        return spec.name + where, f"INVALID: {exc}"
    text = " ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in values.items())
    return spec.name + where, text


def monitor(args: argparse.Namespace) -> int:
    """The latest frame of every id with its rate, decoded, redrawn in place on a terminal
    (a snapshot per interval otherwise); --json prints one object per snapshot."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    bus = open_bus(args.bus)
    latest: dict[int, tuple[bytes, int]] = {}  # id -> (last payload, count)
    n, t0 = 0, time.monotonic()
    end = None if args.duration is None else t0 + args.duration
    next_draw = t0 + args.interval
    tty = sys.stdout.isatty() and not args.json

    def draw() -> None:
        elapsed = max(time.monotonic() - t0, 1e-9)
        rows = []
        for arb in sorted(latest):
            data, count = latest[arb]
            kind, text = describe_frame(arb, data)
            rows.append({"id": arb, "kind": kind, "count": count, "rate_hz": count / elapsed,
                         "data": data.hex(), "decoded": text})
        if args.json:
            print(json.dumps({"t": round(elapsed, 3), "frames": n, "ids": rows}), flush=True)
            return
        lines = [f"sea bus monitor {args.bus}: {n} frames in {elapsed:.1f} s"]
        lines += [f"{r['id']:03X} {r['kind']:<22} {r['rate_hz']:7.1f}/s  {r['data']:<16}  "
                  f"{r['decoded']}" for r in rows]
        print(("\x1b[H\x1b[J" if tty else "") + "\n".join(lines), flush=True)

    try:
        while not stop.is_set() and (args.count is None or n < args.count):
            now = time.monotonic()
            if end is not None and now >= end:
                break
            msg = bus.recv(timeout=min(0.1, max(0.0, next_draw - now)))
            if msg is not None and not msg.is_error_frame and not msg.is_extended_id:
                data, count = latest.get(msg.arbitration_id, (b"", 0))
                latest[msg.arbitration_id] = (bytes(msg.data), count + 1)
                n += 1
            if time.monotonic() >= next_draw:
                draw()
                next_draw += args.interval
    finally:
        bus.shutdown()
    draw()
    return 0


def estop(args: argparse.Namespace) -> int:
    with ModuleGroup(args.bus, ALL_NODES) as group:
        found = group.discover(0.3, full=True).found
        group.estop()
        try:
            group.wait_for_state(State.ESTOP, found, timeout=1.0)
        except StateError:
            pass  # reported below, node by node
        states = {n: s for n, s in group.states.items() if n in found}
    latched = [n for n, s in states.items() if s == State.ESTOP]
    if not found:  # sent all the same: a module that did not answer the scan may still hear it
        raise EnvironmentProblem(f"no module answered on {args.bus}: the e-stop was broadcast, "
                                 "but no module was heard to latch it")
    _emit(args, {"latched": latched, "heard": sorted(found)},
          f"e-stop latched on {len(latched)} of {len(found)} module(s) heard")
    return 0 if len(latched) == len(found) else 1


def clear(args: argparse.Namespace) -> int:
    """Clear the named modules, or with no --node every module heard (one broadcast)."""
    with ModuleGroup(args.bus, args.node or ALL_NODES) as group:
        try:
            if args.node:
                group.clear()
                nodes = args.node
            else:
                nodes = sorted(group.discover(0.3, full=True).found)
                if not nodes:
                    raise EnvironmentProblem(f"no module answered on {args.bus}: nothing cleared")
                group.nmt(Nmt.CLEAR, 0)
                group.wait_for_state(State.DISABLED, nodes)
        except StateError as exc:
            print(f"sea bus clear: {exc}", file=sys.stderr)
            return 1
    _emit(args, {"cleared": nodes}, f"cleared {nodes}: DISABLED")
    return 0


def config(args: argparse.Namespace) -> int:
    if (args.action == "set") != (args.value is not None):
        print("sea bus config: 'set' takes a VALUE, 'get' does not", file=sys.stderr)
        return 2
    with ModuleGroup(args.bus, args.node) as group:
        try:
            if args.action == "get":
                values = group.read_all(args.register)
            else:
                values = {n: v[args.register] for n, v in
                          group.configure({args.register: args.value}).items()}
        except ValueError as exc:
            print(f"sea bus config: {exc}", file=sys.stderr)
            return 2
        except DriverError as exc:
            print(f"sea bus config: {exc}", file=sys.stderr)
            return 1
    _emit(args, {str(n): v for n, v in values.items()},
          "\n".join(f"node {n}: {args.register} = {v:g}" for n, v in values.items()))
    return 0


def set_id(args: argparse.Namespace) -> int:
    """Renumber one module, addressed by serial number. Refused when another module already
    answers at the new id (unless --force) and, by the module itself, unless it is DISABLED."""
    if not 1 <= args.node <= 127:
        print(f"sea bus set-id: --node must be 1..127, not {args.node}", file=sys.stderr)
        return 2
    with ModuleGroup(args.bus, ALL_NODES) as group:
        found = group.discover(0.3, full=True).found
        if args.node in found:
            try:
                holder = int(group.read(args.node, "serial_number"))
            except ConfigError:
                holder = None
            if holder == args.serial:
                _emit(args, {"serial": args.serial, "node": args.node, "previous": args.node},
                      f"serial {args.serial:#x} is node {args.node} already")
                return 0
            if not args.force:
                who = "a module that does not say its serial" if holder is None else \
                    f"serial {holder:#x}"
                print(f"sea bus set-id: node {args.node} is taken by {who}; pick a free id "
                      "(sea bus scan) or pass --force", file=sys.stderr)
                return 1
        try:
            previous = group.assign_id(args.serial, args.node)
            held = int(group.read(args.node, "serial_number"))
        except DriverError as exc:
            print(f"sea bus set-id: {exc}", file=sys.stderr)
            return 1
    if held != args.serial:
        print(f"sea bus set-id: node {args.node} now reads serial {held:#x}, not "
              f"{args.serial:#x}: two modules share the id", file=sys.stderr)
        return 1
    _emit(args, {"serial": args.serial, "node": args.node, "previous": previous},
          f"serial {args.serial:#x}: node {previous} -> {args.node}")
    return 0


def decode(args: argparse.Namespace) -> int:
    """candump -L lines from a file or stdin, each with its message and signals (cantools)."""
    from .decode import decode_lines, dbc_decoder
    decoder = dbc_decoder()
    if args.file is None:
        decode_lines(sys.stdin, decoder)
        return 0
    with open(args.file) as f:
        decode_lines(f, decoder)
    return 0
