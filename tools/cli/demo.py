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
import shlex

from . import control
from .log import plot_preset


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
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    argv = ["--sim", args.world, "--controller", args.controller,
            "--duration", str(args.duration), "--log", args.log]
    argv += ["--json"] * args.json + ["--quiet"] * args.quiet
    run_args = control.options().parse_args(argv)
    run_args.prog = "demo"
    code = control.run(run_args)
    if args.plot:
        plot_preset(args.log, args.plot)
        if not args.json:
            print(f"  plot: {args.plot}")
    if not args.json:
        print(f"  see it in Foxglove: sea log serve {shlex.quote(args.log)}   (it prints the "
              "link to open; layout: docs/foxglove-layout.json)")
    return code
