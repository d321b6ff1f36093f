"""`--live [PORT]` and `--live-host`: serving a run's channels over Foxglove's WebSocket
protocol (foxglove-sdk's server, in the log writer's process), for `sea control`, `sea sim`
and `sea log serve`."""

from __future__ import annotations

import argparse

DEFAULT_PORT = 8765  # Foxglove's own default for a WebSocket connection
DEFAULT_HOST = "127.0.0.1"  # this machine only, unless asked


def port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r}: a TCP port is 0 to 65535 (0: any free one)")
    return value


def add_options(p: argparse.ArgumentParser, always: bool = False) -> None:
    """The options; with `always`, the command serves whatever they say (`sea log serve`)."""
    if always:
        p.add_argument("--port", type=port, default=DEFAULT_PORT,
                       help=f"the WebSocket port ({DEFAULT_PORT}; 0: any free one)")
    else:
        p.add_argument("--live", type=port, nargs="?", const=DEFAULT_PORT, default=None,
                       metavar="PORT",
                       help="serve the run live over Foxglove's WebSocket protocol, on PORT "
                            f"({DEFAULT_PORT} when not given; 0: any free one): open "
                            "ws://127.0.0.1:PORT in Foxglove")
    p.add_argument("--live-host", default=DEFAULT_HOST, metavar="HOST",
                   help=f"the address the live view listens on ({DEFAULT_HOST}: this machine "
                        "only; a network address opens the robot's data to that network, "
                        "without authentication)")


def address(args: argparse.Namespace) -> tuple[str, int] | None:
    """(host, port) to serve on, or None."""
    chosen = getattr(args, "port", None) if getattr(args, "live", None) is None else args.live
    return None if chosen is None else (args.live_host, chosen)
