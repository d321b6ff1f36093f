"""`sea demo`: the main job on a fresh machine. The three-window shape controller drives the
embedded simulated snake through a random peg board, over CAN, for 60 s of simulated time
(lockstep). It writes the run to `demo.mcap`, prints its progress (sim.progress) and loop
statistics, and saves a PNG of the shape parameters over time (sigma_d and F_sigma, as in the
paper's Fig. 5).

It is `sea control --sim pegs:1 --controller three-windows --duration 60 --log demo.mcap`
followed by `sea log plot demo.mcap --preset shape -o demo-shape.png`; it ends with the
command that shows the log in Foxglove (`sea log serve demo.mcap`).
"""

from __future__ import annotations

import argparse
import json
import shlex

from . import control
from .warm_plot import WarmPlot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the shape controller on the embedded simulated snake in "
                       "pegs: log, summary, plot", description=__doc__)
    p.add_argument("--duration", type=float, default=60.0,
                   help="simulated seconds of control, between 2 s ramps in and out (60)")
    p.add_argument("--world", default="pegs:1", help="the embedded world (see sea control)")
    p.add_argument("--controller", default="three-windows",
                   help="the controller, by name or TOML file (see sea control)")
    p.add_argument("--log", default="demo.mcap", help="the MCAP log to write (demo.mcap)")
    p.add_argument("--plot", default="demo-shape.png", metavar="FILE.png",
                   help="PNG of sigma_d and F_sigma (demo-shape.png)")
    p.add_argument("--goal", type=_offset, metavar="X,Y",
                   help="instead: a planner steers nine-windows through the command channel "
                        "to the goal X,Y m from the start (on pegs:1100 unless --world), and "
                        "the run's picture is saved beside the log")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _offset(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: X,Y in metres, e.g. 0.5,0.25") from None
    return x, y


def run_goal(args: argparse.Namespace) -> int:
    """`sea demo --goal X,Y`: one goal-directed run (tools/experiments/goal.py) and its picture."""
    from pathlib import Path

    from ..experiments.goal import drive
    from .log import cmd_render
    world = args.world if args.world != "pegs:1" else "pegs:1100"
    log = Path(args.log)
    result = drive("nine-windows", {}, world, args.goal, args.duration, log)
    picture = str(log.with_suffix(".png"))
    cmd_render(argparse.Namespace(file=str(log), output=picture, view=None, every=5))
    if args.json:
        print(json.dumps({**result, "picture": picture}))
        return 0 if result["reached"] else 1
    how = (f"reached in {result['time_to_goal_s']:.1f} s after the ramp-in, "
           f"{result['path_to_goal_m']:.2f} m of path" if result["reached"] else
           f"not reached: closest {result['closest_m']:.2f} m")
    print(f"sea demo: nine-windows steered to {args.goal[0]:g},{args.goal[1]:g} m on {world}: "
          f"{how}\n  log: {log}\n  picture: {picture}")
    return 0 if result["reached"] else 1


def run(args: argparse.Namespace) -> int:
    if args.goal is not None:
        return run_goal(args)
    argv = ["--sim", args.world, "--controller", args.controller,
            "--duration", str(args.duration), "--log", args.log]
    argv += ["--json"] * args.json + ["--quiet"] * args.quiet
    run_args = control.options().parse_args(argv)
    run_args.prog = "demo"
    warm = WarmPlot() if args.plot else None  # matplotlib's import while the run goes
    try:
        code = control.run(run_args)
        if args.plot:
            warm.draw(args.log, args.plot)
            if not args.json:
                print(f"  plot: {args.plot}")
    finally:
        if warm is not None:
            warm.close()
    if not args.json:
        print(f"  see it in Foxglove: sea log serve {shlex.quote(args.log)}   (it prints the "
              "link to open; layout: docs/foxglove-layout.json)")
    return code
