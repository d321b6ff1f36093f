"""The `sea` command line: one console script, subcommands beside the code they drive."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import traceback

# MuJoCo picks its GL back-end when first imported: headless offscreen pictures of the 3-D
# worlds (sim/physics/mujoco/render.py) need EGL, unless the user chose another
os.environ.setdefault("MUJOCO_GL", "egl")

from .. import version
from . import bus, control, demo, experiment, log, sim, steer
from .errors import EXIT_OK, explain, writable

# the options that name a file a command writes
OUTPUTS = ("output", "log", "record", "plot", "out_file")

EPILOG = """exit codes: 0 success; 1 the run failed its purpose (a safe stop, a lost module, a failed
check); 2 bad usage; 3 the environment (a bus that cannot be opened, no modules answering, a
missing library or extra, no hub, a port in use, a path that cannot be written)"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sea", description="shape-compliance: SEA modules, shape-based control, simulation",
        epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    parser.add_argument("--debug", action="store_true",
                        help="on an error, print the traceback as well as the message")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (demo, control, experiment, sim, bus, log, steer):
        module.register(sub)
    _describe(parser)
    return parser


def _describe(parser: argparse.ArgumentParser) -> None:
    """Every subcommand without a description of its own gets its one-line help as one, so
    `sea log info --help` says what it does."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, child in action.choices.items():
                child.description = child.description or helps.get(name)
                _describe(child)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    # python-can warns through logging about optional libraries it lacks (uptime, vendor
    # libraries): an error says what matters, once
    logging.getLogger("can").setLevel(logging.DEBUG if args.debug else logging.ERROR)
    try:
        for name in OUTPUTS:  # before any work: a run must not end unable to write its result
            path = getattr(args, name, None)
            if isinstance(path, str) and path != "-":
                writable(path)
        return args.func(args)
    except BrokenPipeError:  # `sea log candump run.mcap | head`: the reader has had enough
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (Exception, KeyboardInterrupt) as exc:
        code, message = explain(exc)
        if args.debug:
            traceback.print_exc()
        name = " ".join(filter(None, (args.command, getattr(args, "bus_command", None),
                                      getattr(args, "log_command", None))))
        print(f"sea {name}: {message}", file=sys.stderr)
        return code
