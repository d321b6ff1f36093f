"""`sea log`: read run logs (MCAP). Every command reads the file linearly, so it works on a file
that is still being written or was killed.

    sea log info run.mcap [--json]
    sea log plot run.mcap --field /shape.sigma_d --field /loop.execution -o run.png
    sea log plot run.mcap --preset shape -o shape.png       # Fig. 2 / Fig. 5: sigma_d, F_sigma
    sea log export run.mcap --csv /joints -o joints.csv
    sea log candump run.mcap | python -m cantools decode "$(sea bus dbc)"
    sea log busload run.mcap --bitrate 1000000
    sea log recover killed.mcap -o fixed.mcap
    sea log render run.mcap -o run.gif                       # the world from /scene: GIF or PNG
    sea log serve run.mcap                                   # replay it to Foxglove's live view
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections import Counter, defaultdict

from sea_modules.busload import frame_bits
from sim.progress import describe, measure, wave_period
from sim.robots import ROBOTS

from ..daemon.stats import LoopStats
from ..scene_render import VIEWS
from .bar import frame_bar, wanted
from .live import add_options as add_live_options
from ..mcaplog import checked_log, is_finished, read_messages, read_metadata, recover
from .log_plot import plot_fields, plot_preset


LOG = "an MCAP run log (sea control --log)"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="inspect, plot, export and repair MCAP run logs",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cmds = p.add_subparsers(dest="log_command", required=True, metavar="COMMAND")
    info = cmds.add_parser("info", help="channels, counts, rates, loop statistics, events")
    info.add_argument("file", help=LOG)
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.set_defaults(func=cmd_info)
    plot = cmds.add_parser("plot", help="fields against time, as a PNG")
    plot.add_argument("file", help=LOG)
    plot.add_argument("--field", action="append", default=[],
                      help="TOPIC.FIELD, e.g. /shape.sigma_d (arrays plot one line per entry)")
    plot.add_argument("--preset", choices=["shape"], help="shape: sigma_d and F_sigma (Fig. 2/5)")
    plot.add_argument("-o", "--output", required=True, metavar="FILE.png", help="the PNG to write")
    plot.set_defaults(func=cmd_plot)
    export = cmds.add_parser("export", help="one topic as CSV")
    export.add_argument("file", help=LOG)
    export.add_argument("--csv", required=True, metavar="TOPIC",
                        help="the topic to export, e.g. /joints (one column per array entry)")
    export.add_argument("-o", "--output", help="default: standard output")
    export.set_defaults(func=cmd_export)
    dump = cmds.add_parser("candump", help="the raw frames, candump -L format")
    dump.add_argument("file", help=LOG)
    dump.add_argument("--interface", default="vcan0", help="interface name written on each line")
    dump.set_defaults(func=cmd_candump)
    load = cmds.add_parser("busload", help="bus utilisation per second, worst-case stuffing")
    load.add_argument("file", help=LOG)
    load.add_argument("--bitrate", type=_bitrate, default=1_000_000,
                      help="the bus's bit rate, bit/s (1000000)")
    load.add_argument("--json", action="store_true", help="machine-readable output")
    load.set_defaults(func=cmd_busload)
    rec = cmds.add_parser("recover", help="rebuild a finished file from a killed one")
    rec.add_argument("file", help="the killed or unfinished log")
    rec.add_argument("-o", "--output", required=True, metavar="FILE.mcap",
                     help="the finished log to write")
    rec.set_defaults(func=cmd_recover)
    ren = cmds.add_parser("render", help="the simulated world over time, from /scene: .gif, "
                          "or a .png strip")
    ren.add_argument("file", help=LOG)
    ren.add_argument("-o", "--output", required=True, metavar="FILE.gif|FILE.png",
                     help="a GIF or a PNG strip of four moments")
    ren.add_argument("--view", choices=VIEWS, default=None,
                     help="top (from above: the planar worlds' default) or 3d (perspective: "
                          "the 3-D worlds' default)")
    ren.add_argument("--every", type=_positive_int, default=5, metavar="N",
                     help="a GIF shows every Nth /scene update (5: 2 frames per second of run)")
    ren.set_defaults(func=cmd_render)
    srv = cmds.add_parser("serve", help="replay a log to Foxglove's live view (WebSocket)")
    srv.add_argument("file", help=LOG)
    add_live_options(srv, always=True)
    srv.add_argument("--speed", type=float, default=1.0, help="replay speed (1: as recorded)")
    srv.add_argument("--loop", action="store_true", help="start again at the end")
    srv.set_defaults(func=cmd_serve)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: a whole number, 1 or more")
    return value


def _bitrate(text: str) -> float:
    value = float(text)
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: a bit rate is a positive number of bit/s")
    return value


# ---------------------------------------------------------------------- info
def summarise(path: str) -> dict:
    """What `sea log info` shows; its loop statistics are the daemon summary's, from the same
    records (tools.daemon.loop.LoopStats)."""
    counts: Counter = Counter()
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    events, loop, world_t, com = [], [], [], []
    commands = []
    for topic, t, msg in read_messages(checked_log(path), decode={"/events", "/loop", "/world",
                                                               "/command"}):
        counts[topic] += 1
        if topic == "/command":
            commands.append({"t": round(t, 4), **msg})
        first.setdefault(topic, t)
        last[topic] = t
        if topic == "/events":
            events.append({"t": round(t, 4), **msg})
        elif topic == "/loop":
            loop.append(msg)
        elif topic == "/world" and msg.get("phase", "run") == "run":  # control, as the
            world_t.append(t)  # daemon's summary counts it (not the ramp-out)
            com.append(msg["com"])
    start = min(first.values(), default=0.0)
    end = max(last.values(), default=0.0)
    duration = end - start
    stats = {k: (round(v, 1) if isinstance(v, float) else v)
             for k, v in LoopStats.replay(loop).summary().items()}
    return {
        "file": str(path), "finished": is_finished(path), "duration_s": round(duration, 4),
        "channels": {topic: {"messages": counts[topic],
                             "rate_hz": round(counts[topic] / duration, 2) if duration > 0 else None}
                     for topic in sorted(counts)},
        "loop": stats, "events": events, "commands": commands,
        "metadata": (meta := read_metadata(path)),
        "progress": log_progress(world_t, com, meta.get("run", {})),
    }


def log_progress(t: list, com: list, run: dict) -> dict | None:
    """sim.progress's figures from the logged centre of mass (the daemon's summary computes
    the same from the simulator's samples), or None without a world or a travelling wave."""
    period = wave_period(float(run.get("omega", 0.0)))
    if not com or period is None or run.get("robot") not in ROBOTS:
        return None
    return measure(t, com, period, start=float(run.get("ramp", 0.0)),
                   body_length=ROBOTS[run["robot"]].body_length).as_dict()


def cmd_info(args) -> int:
    s = summarise(args.file)
    if args.json:
        print(json.dumps(s, indent=2))
        return 0
    state = "finished" if s["finished"] else "UNFINISHED (read up to its last complete chunk)"
    print(f"{s['file']}: {state}, {s['duration_s']:.2f} s")
    run = s["metadata"].get("run", {})
    if run:
        print(f"  run: {run.get('controller')} on {run.get('robot')} via {run.get('bus')}, "
              f"{s['metadata'].get('clock', {}).get('mode', run.get('mode'))} at "
              f"{run.get('rate')} Hz, version {run.get('version')}")
    for topic, c in s["channels"].items():
        print(f"  {topic:10s} {c['messages']:8d} messages  {c['rate_hz'] or 0:8.1f} Hz")
    lp = s["loop"]
    if lp["cycles"]:
        print(f"  loop: {lp['cycles']} cycles, execution p50/p99 {lp['execution_us_p50']}/"
              f"{lp['execution_us_p99']} us, lateness p50/p99 {lp['lateness_us_p50']}/"
              f"{lp['lateness_us_p99']} us, overruns {lp['overruns']}, missing feedback "
              f"{lp['missing_feedback']}")
    if s["progress"]:
        print("  " + describe(s["progress"]))
    for e in s["events"]:
        print(f"  {e['t']:9.3f} s  {e['level']:7s} {e['kind']}: {e['text']}")
    for c in s["commands"]:
        said = " ".join(f"{k}={v}" for k, v in (c["params"] or {}).items()) \
            if isinstance(c["params"], dict) else repr(c["params"])
        print(f"  {c['t']:9.3f} s  command {'taken  ' if c['accepted'] else 'REFUSED'} {said}"
              + (f": {c['reason']}" if c["reason"] else ""))
    return 0


def cmd_plot(args) -> int:
    if args.preset:
        out = plot_preset(args.file, args.output, args.preset)
    elif args.field:
        out = plot_fields(args.file, args.field, args.output)
    else:
        raise ValueError("give --field TOPIC.FIELD (repeatable) or --preset shape")
    print(f"sea log: wrote {out}")
    return 0


def cmd_export(args) -> int:
    rows, header = [], None
    for topic, t, msg in read_messages(checked_log(args.file), {args.csv}):
        flat = {"t": t}
        for k, v in msg.items():
            if isinstance(v, list) and v and isinstance(v[0], str):
                continue  # labels (the joints' names), not data
            if isinstance(v, list) and v and not isinstance(v[0], (list, dict)):
                flat.update({f"{k}[{i}]": x for i, x in enumerate(v)})
            elif not isinstance(v, (list, dict)):
                flat[k] = v
        header = header or list(flat)
        rows.append(flat)
    if not rows:
        raise ValueError(f"{args.file}: no messages on {args.csv}")
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    try:
        w = csv.DictWriter(out, fieldnames=header, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    finally:
        if args.output:
            out.close()
    return 0


# ---------------------------------------------------------------------- frames
def frames(path: str):
    """(time s, arbitration id, data bytes) of every logged frame."""
    for _, _, msg in read_messages(checked_log(path), {"/can"}):
        for t, fid, data in msg["frames"]:
            yield float(t), int(fid), bytes.fromhex(data)


def cmd_candump(args) -> int:
    out = sys.stdout
    for t, fid, data in frames(args.file):
        out.write(f"({t:.6f}) {args.interface} {fid:03X}#{data.hex().upper()}\n")
    return 0


def busload(path: str, bitrate: float) -> list[dict]:
    bits: dict[int, int] = defaultdict(int)
    count: dict[int, int] = defaultdict(int)
    for t, _, data in frames(path):
        second = int(t)
        bits[second] += frame_bits(len(data))
        count[second] += 1
    return [{"second": s, "frames": count[s], "bits": bits[s],
             "load_pct": round(100.0 * bits[s] / bitrate, 2)} for s in sorted(bits)]


def cmd_busload(args) -> int:
    rows = busload(args.file, args.bitrate)
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"{'second':>6s} {'frames':>7s} {'bits':>8s} {'load %':>7s}   (worst-case stuffing, "
          f"{args.bitrate / 1e6:g} Mbit/s)")
    for r in rows:
        print(f"{r['second']:6d} {r['frames']:7d} {r['bits']:8d} {r['load_pct']:7.2f}")
    return 0


def cmd_recover(args) -> int:
    checked_log(args.file)
    n = recover(args.file, args.output)
    print(f"sea log: recovered {n} messages into {args.output}")
    return 0


def cmd_render(args) -> int:
    """The run from its /scene, seen from above (planar worlds) or in perspective (3-D)."""
    from .. import scene_render
    path = checked_log(args.file)
    updates = [(t, m) for _, t, m in read_messages(path, {"/scene"})]
    if not updates:
        raise ValueError(f"{args.file}: no /scene messages (a log of a simulated world has "
                         "them since version 0.17; a robot's log has no world to draw)")
    meta = read_metadata(path)
    planar = meta.get("scene", {}).get("planar") == "true"
    view = args.view or ("top" if planar else "3d")
    shots = scene_render.shots(updates)
    title = f"{meta['run']['controller']}, " if meta.get("run", {}).get("controller") else ""
    if not args.output.endswith(".gif"):
        scene_render.strip(args.output, shots, view, title)
        print(f"sea log render: wrote {args.output}", flush=True)
        return 0
    shots = shots[::args.every]
    print(f"sea log render: writing {args.output}, {len(shots)} frames (Ctrl-C stops it; the "
          "file is then incomplete)", file=sys.stderr, flush=True)
    with frame_bar(len(shots), wanted()) as advance:
        scene_render.animate(args.output, shots, view, title, progress=advance)
    print(f"sea log render: wrote {args.output} ({len(shots)} frames)", flush=True)
    return 0


def cmd_serve(args) -> int:
    """Replay the log to Foxglove's live view once a viewer subscribes (again and again with
    --loop), and serve until Ctrl-C."""
    import signal
    import threading

    from ..logfile import deep_link, live_url
    from ..replay import Replay
    from .live import address
    path = checked_log(args.file)
    if not args.speed > 0:
        raise ValueError(f"--speed must be positive, got {args.speed:g}")
    host, port = address(args)
    replay = Replay(path, host, port)
    url = live_url(host, replay.port)
    print(f"sea log serve: {path} on {url} ({args.speed:g}x{', looping' if args.loop else ''})"
          f"\n  open in Foxglove: {deep_link(url)}\n  (or Open connection, Foxglove WebSocket, "
          f"{url}); the replay starts when a viewer subscribes; Ctrl-C stops", flush=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        replay.run(stop, args.speed, args.loop,
                   on_pass=lambda n: print(f"sea log serve: sent {n} messages", flush=True))
    finally:
        replay.close()
    return 0
