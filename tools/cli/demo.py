"""`sea demo`: the main job on a fresh machine. The obstacle-aided gait (travelling windows
with directional compliance and a proprioceptive unjamming turn, docs/controller.md), holding
the heading it starts in (the held heading: an outer loop on the estimate from the modules'
IMUs, docs/controller.md), drives the embedded simulated snake across a random peg board, over
CAN, in lockstep, until the front half of the body has left the pegs (the paper's end of a
trial, section VI) or 120 s have passed. It prints where the front half left: past the far
side (across the board), by a side (the paper counts that as through; the snake did not get
across), back out through the entry, or not at all; with the time, its progress
(sim.world.progress) and loop statistics. It writes the run to `demo.mcap`, a picture of the
run (`demo.png`: the whole board with the pegs' hull, four moments seen from above, and the
commanded heading beside the estimated one and the simulator's truth) and the shape
parameters over time (`demo-shape.png`, sigma_d and F_sigma, as in the paper's Fig. 5).

It is `sea control --sim pegs:1 --controller obstacle-aided --heading 0 --duration 120 --log
demo.mcap` with fig10's end of a trial, then `sea log render demo.mcap -o demo.png` and
`sea log plot demo.mcap --preset shape -o demo-shape.png`; it ends with the command that shows
the log in Foxglove (`sea log serve demo.mcap`). `--heading off` runs the gait torque-only, as
the paper's controllers run; `--controller NAME` runs any other snake controller on the same
board; `--world rocks:SEED` runs the caterpillar over a rock pile (fig7's end of a trial).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import shlex

from . import control
from .warm_plot import WarmPlot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the shape controller on the embedded simulated snake in "
                       "pegs: log, summary, plot", description=__doc__)
    p.add_argument("--duration", type=float, default=120.0,
                   help="simulated seconds of control at most, after the 2 s ramp-in: the run "
                        "ends sooner once the front half is through the pegs (120)")
    p.add_argument("--world", default="pegs:1", help="the embedded world (see sea control)")
    p.add_argument("--controller", default=None,
                   help="the controller, by name or TOML file (see sea control; "
                        "obstacle-aided, and caterpillar on a rock pile)")
    p.add_argument("--heading", type=_heading, default=0.0, metavar="DEG|off",
                   help="hold this heading, degrees from the one the snake starts in (0); "
                        "off: the controller alone, torque-only")
    p.add_argument("--log", default="demo.mcap", help="the MCAP log to write (demo.mcap)")
    p.add_argument("--plot", default="demo-shape.png", metavar="FILE.png",
                   help="PNG of sigma_d and F_sigma (demo-shape.png)")
    p.add_argument("--picture", metavar="FILE.png",
                   help="PNG of the run seen from above, four moments (beside the log: "
                        "demo.png)")
    p.add_argument("--goal", type=_offset, metavar="X,Y",
                   help="instead: a planner steers nine-windows through the command channel "
                        "to the goal X,Y m from the start (on pegs:1100 unless --world), and "
                        "the run's picture is saved beside the log")
    p.add_argument("--imu-divider", type=int, default=1, metavar="N",
                   help="the modules' IMU frames every N SYNCs, and the estimate of the "
                        "body's heading from them (1; 0: off, as sea control)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _heading(text: str) -> float | None:
    if text.strip().lower() in ("off", "none"):
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r}: degrees, e.g. 0 or -30, or off")
    return value


def _offset(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: X,Y in metres, e.g. 0.5,0.25") from None
    return x, y


def run_goal(args: argparse.Namespace) -> int:
    """`sea demo --goal X,Y`: one goal-directed run (tools/experiments/goal.py) and its picture."""
    from pathlib import Path

    from ..experiments.goal import REACH, drive
    from .log import render_log
    world = args.world if args.world != "pegs:1" else "pegs:1100"
    log = Path(args.log)
    result = drive("nine-windows", {}, world, args.goal, args.duration, log, stop_at_goal=True)
    picture = str(log.with_suffix(".png"))
    note = (f"goal reached at {result['time_to_goal_s']:.1f} s of control; stopped there"
            if result["reached"] else f"goal not reached: closest {result['closest_m']:.2f} m")
    with contextlib.redirect_stdout(io.StringIO()):  # its own line below
        render_log(str(log), picture, goal=tuple(result["goal"]), reach=REACH, note=note)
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
    if not args.duration > 0:  # said in demo's own terms before either kind of run starts
        raise ValueError(f"--duration {args.duration:g}: a positive number of seconds ('inf' "
                         "runs until stopped)")
    if args.goal is not None:
        return run_goal(args)
    from pathlib import Path

    from ..daemon.session import Hooks
    from ..experiments.fig10 import _ended
    from .log import render_log
    kind = args.world.split(":")[0]
    planar, pile = kind in ("pegs", "lattice", "hex"), kind == "rocks"
    controller = args.controller or ("caterpillar" if pile else "obstacle-aided")
    argv = ["--sim", args.world, "--controller", controller,
            "--duration", str(args.duration), "--log", args.log, "--ramp", "2",
            "--imu-divider", str(args.imu_divider)]
    if args.heading is not None:
        argv += ["--heading", str(args.heading)]
    argv += ["--json"] * args.json + ["--quiet"] * args.quiet
    run_args = control.options().parse_args(argv)
    run_args.prog = "demo"
    if planar:
        run_args.hooks = Hooks(until=_ended)  # fig10's end of a trial
    elif pile:
        from ..experiments.fig7 import pile_box, pile_exit
        run_args.hooks = Hooks(until=pile_exit(pile_box(args.world)))  # fig7's
    else:
        run_args.hooks = None
    warm = WarmPlot() if args.plot else None  # matplotlib's import while the run goes
    try:
        code = control.run(run_args)
        if not args.json and (planar or pile):
            print("  " + (verdict(run_args.summary, args.world) if planar else
                          pile_verdict(run_args.summary, args.world)))
        picture = args.picture or str(Path(args.log).with_suffix(".png"))
        with contextlib.redirect_stdout(io.StringIO()):  # its own line below, or the JSON's
            render_log(args.log, picture)
        if not args.json:
            print(f"  picture: {picture}")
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


def _control_and_pace(summary: dict, across: str = "the board") -> tuple[float, str]:
    """(s of control after the ramp-in, the progress along the board and per wave cycle)."""
    cycles = summary.get("cycles") or 0
    control = max(0.0, summary.get("control_time_s", 0.0) - summary.get("ramp_s", 0.0))
    pace = (f"{summary['progress_m']:+.2f} m along {across}, "
            f"{100 * summary['progress_m'] / cycles:+.1f} cm a wave cycle"
            if "progress_m" in summary and cycles else "")
    return control, pace


def verdict(summary: dict, world: str) -> str:
    """The run's outcome in one line, its first word what happened: PAST THE FAR SIDE
    (across the board), OUT BY A SIDE (through by the paper's rule, not across), BACKED OUT,
    or NOT THROUGH; from the daemon's summary (the end of a trial is fig10's, section VI's)."""
    from ..experiments.fig10 import BACKED_OUT, exit_of
    reason = summary.get("reason", "")
    control, pace = _control_and_pace(summary)
    where = exit_of(reason)
    if where == "far":
        return (f"PAST THE FAR SIDE: the front half left the pegs of {world} past the far side "
                f"after {control:.1f} s of control ({pace})")
    if where == "side":
        return (f"OUT BY A SIDE: the front half left the pegs of {world} by a side after "
                f"{control:.1f} s of control, not across the board (the paper's rule counts "
                f"it through; {pace})")
    if reason == BACKED_OUT:
        return f"BACKED OUT: the snake left {world} back through its entry edge ({pace})"
    return (f"NOT THROUGH: after {control:.1f} s of control the front half is still among "
            f"the pegs of {world} ({pace})")


def pile_verdict(summary: dict, world: str) -> str:
    """A rock pile's outcome in one line (fig7's end of a trial): OVER THE PILE, OUT BY A
    SIDE, BACKED OUT or NOT OVER."""
    from ..experiments.fig7 import BACKED_OUT, LEFT_BY_A_SIDE, OVER
    reason = summary.get("reason", "")
    control, pace = _control_and_pace(summary, "the pile")
    if reason == OVER:
        return (f"OVER THE PILE: the front half passed the far edge of {world} after "
                f"{control:.1f} s of control ({pace})")
    if reason == LEFT_BY_A_SIDE:
        return f"OUT BY A SIDE: the front half left {world} by a side ({pace})"
    if reason == BACKED_OUT:
        return f"BACKED OUT: the front half went back off {world} past its near edge ({pace})"
    return f"NOT OVER: after {control:.1f} s of control the snake is still on {world} ({pace})"
