"""`sea log`: read run logs (MCAP). Every command reads the file linearly, so it works on a file
that is still being written or was killed.

    sea log info run.mcap [--json]
    sea log plot run.mcap --field /shape.sigma_d --field /loop.execution -o run.png
    sea log plot run.mcap --preset shape -o shape.png       # Fig. 2 / Fig. 5: sigma_d, F_sigma
    sea log export run.mcap --csv /joints -o joints.csv
    sea log candump run.mcap --decode                          # each frame decoded (cantools)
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

import numpy as np

from sim.world.progress import period_samples, wave_period

from ..logs.reader import check_whole, checked_log, read_messages, read_metadata
from ..logs.recover import recover
from ..logs.render import VIEWS
from . import busload
from .bar import frame_bar, wanted
from .errors import EXIT_OK, EXIT_USAGE
from .live import add_options as add_live_options
from .decode import dbc_decoder
from .log_info import cmd_info, damage_row, damage_text
from .log_plot import plot_fields, plot_preset


LOG = "an MCAP run log (sea control --log)"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="inspect, plot, export and repair MCAP run logs",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cmds = p.add_subparsers(dest="log_command", required=True, metavar="COMMAND")
    info = cmds.add_parser("info", help="channels, counts, rates, loop statistics, events")
    info.add_argument("file", help=LOG)
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.add_argument("--events", action="store_true",
                      help="every steering command, not their summary")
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
    dump.add_argument("--decode", action="store_true",
                      help="each frame's message and signals too, by cantools and the installed "
                           "DBC (as `python -m cantools decode --single-line`)")
    dump.set_defaults(func=cmd_candump)
    load = cmds.add_parser("busload", help="bus utilisation per second, worst-case stuffing, "
                           "and the run's schedule: frames a cycle, and what twice its rate needs")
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
    """candump -L lines, stamped as candump stamps them, with the wall clock (the run's start
    and its clock: the still phase before t = 0 too); with --decode, each with its message and
    signals after ` :: `, as `cantools decode --single-line` gives them, from the installed DBC
    (sea bus dbc)."""
    out = sys.stdout
    decode = dbc_decoder() if args.decode else None
    start_ns = int(read_metadata(checked_log(args.file)).get("time", {}).get("start_ns", 0))
    for t, fid, data in frames(args.file):
        ns = start_ns + int(round(t * 1e9))
        line = f"({ns // 10**9}.{ns % 10**9 // 1000:06d}) {args.interface} {fid:03X}#" \
               f"{data.hex().upper()}"
        out.write(line + (f" :: {decode(fid, data)}" if decode else "") + "\n")
    return 0




def cmd_busload(args) -> int:
    found = list(frames(args.file))
    rows = busload.per_second(found, args.bitrate)
    try:
        plan = busload.schedule(found, args.bitrate)
    except ValueError:  # no control cycles logged (a `sea bus dump`, a run killed at once)
        plan = None
    if args.json:
        print(json.dumps({"seconds": rows, "schedule": plan}))
        return 0
    print(busload.text(rows, plan, args.bitrate))
    return 0


def cmd_recover(args) -> int:
    """Exit 2 when damage was dropped (what of it, on stderr); the good chunks are written."""
    checked_log(args.file)
    done = recover(args.file, args.output)
    print(f"sea log recover: recovered {done.messages} messages into {args.output}")
    if not done.damage:
        return EXIT_OK
    start_ns = int(read_metadata(args.output).get("time", {}).get("start_ns", 0))
    for d in done.damage:
        print(f"sea log recover: dropped, damaged: {damage_text(damage_row(d, start_ns))}",
              file=sys.stderr)
    print("sea log recover: every good chunk after the damage was kept", file=sys.stderr)
    return EXIT_USAGE


def cmd_render(args) -> int:
    """The run from its /scene, seen from above (planar worlds) or in perspective (3-D)."""
    render_log(args.file, args.output, args.view, args.every)
    return 0


def render_log(file: str, output: str, view: str | None = None, every: int = 5,
               goal: tuple[float, float] | None = None, reach: float = 0.0,
               note: str = "") -> None:
    """`sea log render`: the /scene with the overlay (tools.logs.render.Overlay) built from
    the log's /world samples and the run's metadata, and a goal where one is given."""
    from ..logs import render as scene_render
    path = checked_log(file)
    updates, world, chassis, mode = [], [], [], []
    for topic, t, m in read_messages(path, {"/scene", "/world", "/chassis", "/mode"}):
        if topic == "/scene":
            updates.append((t, m))
        elif topic == "/chassis":
            chassis.append((t, m))
        elif topic == "/mode":
            mode.append((t, m))
        elif m.get("phase", "run") == "run":
            world.append((t, m))
    if not updates:
        raise ValueError(f"{file}: no /scene messages: only a run in one of the embedded "
                         "simulator's worlds (sea control --sim pegs:1, free, rocks:1, ...; "
                         "not ideal) logs its world; a run over a bus (real modules, a hub, a "
                         "stream) has none to draw, and `sea sim --record FILE.gif` draws it "
                         "on the simulator's side")
    meta = read_metadata(path)
    run = meta.get("run", {})
    planar = meta.get("scene", {}).get("planar") == "true"
    view = view or ("top" if planar else "3d")
    com, at = _com_samples(world, run)
    shots = scene_render.shots(updates)
    overlay = scene_render.Overlay(start=np.array(world[0][1]["modules"]) if world else None,
                                   com_samples=com, com_times=at, goal=goal, goal_reach=reach,
                                   note=note, hull=scene_render.peg_hull(shots[0]),
                                   heading=heading_series(chassis, mode, world))
    title = f"{run['controller']}, " if run.get("controller") else ""
    if not output.endswith(".gif"):
        scene_render.strip(output, shots, view, title, overlay=overlay)
        print(f"sea log render: wrote {output}", flush=True)
        return
    shots = shots[::every]
    print(f"sea log render: writing {output}, {len(shots)} frames (Ctrl-C stops it; the "
          "file is then incomplete)", file=sys.stderr, flush=True)
    with frame_bar(len(shots), wanted()) as advance:
        scene_render.animate(output, shots, view, title, progress=advance, overlay=overlay)
    print(f"sea log render: wrote {output} ({len(shots)} frames)", flush=True)


def heading_series(chassis: list, mode: list, world: list) -> dict | None:
    """The run's heading (deg) for its picture, or None without an estimate: the host's
    estimate (/chassis's heading, the body's mean axis), the commanded heading where one was
    held (/mode's heading_target), and the simulator's truth of the same axis (/world's
    module centres, tools.experiments.heading.body_axis) from the estimate's first value."""
    from ..experiments.heading import body_axis
    rows = [(t, m["heading"]) for t, m in chassis if "heading" in m]
    if not rows:
        return None
    if world:  # the run's control, as the world's samples are (not the ramp-out after it)
        rows = [r for r in rows if r[0] <= world[-1][0] + 1e-9] or rows
    t = np.array([a for a, _ in rows])
    out = {"t": t, "estimate": np.degrees([b for _, b in rows])}
    targets = [(a, m["heading_target"]) for a, m in mode if "heading_target" in m]
    if targets:
        tt = np.array([a for a, _ in targets])
        out["target"] = np.degrees(np.interp(t, tt, [b for _, b in targets]))
    if len(world) > 1:
        tw = np.array([a for a, _ in world])
        truth = np.unwrap([body_axis(np.asarray(m["modules"])) for _, m in world])
        truth = np.degrees(truth - truth[0]) + out["estimate"][0]
        out["truth"] = np.interp(t, tw, truth)
    return out


def _com_samples(world: list, run: dict):
    """The centre of mass at the ramp's end and once a wave period after (sim.world.progress's
    samples), and their times; (None, None) without a travelling wave."""
    period = wave_period(float(run.get("omega", 0.0)))
    if period is None or len(world) < 2:
        return None, None
    t, start = [w[0] for w in world], float(run.get("ramp", 0.0))
    samples = period_samples(t, [w[1]["com"] for w in world], period, start)
    return samples, start + period * np.arange(len(samples))


def cmd_serve(args) -> int:
    """Replay the log to Foxglove's live view once a viewer subscribes (again and again with
    --loop), and serve until Ctrl-C."""
    import signal
    import threading

    from ..logs.live_view import deep_link, live_url
    from ..logs.replay import Replay
    from .live import address
    path = checked_log(args.file)
    if not args.speed > 0:
        raise ValueError(f"--speed must be positive, got {args.speed:g}")
    check_whole(path)  # a damaged log: said now, not halfway through the replay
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
