"""`sea steer`: steer a running daemon's gait through its command channel (`sea control
--command-socket`), as a planner would (tools/daemon/steer_client.py is the same in Python).

    sea steer kappa=0.3 omega=0.8            # new targets: taken whole, or refused whole
    sea steer --get                          # the parameters, their targets and limits
    sea steer --watch [--every 0.2]          # the parameters as they move, until Ctrl-C
    sea steer --socket /run/sea.sock amplitude=0.8
"""

from __future__ import annotations

import argparse
import json

from ..daemon.commands import default_socket_path
from ..daemon.steer_client import SteerClient, SteerRefused


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("steer", help="change a running gait's kappa, omega, amplitude, eta "
                       "(or the hexapod's height, roll)", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("params", nargs="*", metavar="NAME=VALUE", type=_assignment,
                   help="targets, e.g. kappa=0.3 omega=-1")
    p.add_argument("--socket", default=default_socket_path(),
                   help=f"the daemon's command socket ({default_socket_path()})")
    p.add_argument("--get", action="store_true",
                   help="print the parameters now: values, targets and limits")
    p.add_argument("--watch", action="store_true", help="print them every --every s")
    p.add_argument("--every", type=float, default=0.2, help="seconds between --watch lines")
    p.add_argument("--json", action="store_true", help="print the daemon's replies as JSON")
    p.set_defaults(func=run)


def _assignment(text: str) -> tuple[str, float]:
    name, eq, value = text.partition("=")
    try:
        if not (eq and name):
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: NAME=NUMBER, e.g. kappa=0.3") from None


def _line(state: dict) -> str:
    values = " ".join(f"{k}={v:.4g}" + (f"->{state['targets'][k]:.4g}"
                                        if abs(state["targets"][k] - v) > 1e-9 else "")
                      for k, v in sorted(state["values"].items()))
    return f"t={state['t']:.2f} s  {values}"


def _table(state: dict) -> str:
    """--get: each parameter's value now, its target, and its limits (range, slew rate)."""
    lines = [f"t={state['t']:.2f} s", f"  {'parameter':10s} {'value':>9s} {'target':>9s}   "
             "range, slew rate"]
    for k, v in sorted(state["values"].items()):
        lim = state.get("limits", {}).get(k, {})
        limits = (f"{lim['low']:g} to {lim['high']:g}, {lim['rate']:g} /s"
                  if {"low", "high", "rate"} <= set(lim) else "")
        lines.append(f"  {k:10s} {v:9.4g} {state['targets'][k]:9.4g}   {limits}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if not (args.params or args.get or args.watch):
        raise ValueError("give NAME=VALUE targets, --get or --watch")
    if not args.every > 0:
        raise ValueError("--every must be positive")
    with SteerClient(args.socket) as client:
        if args.params:
            try:
                reply = client.set(**dict(args.params))
            except SteerRefused as exc:
                print(f"sea steer: refused, nothing changed: {exc}")
                return 1
            print(json.dumps(reply) if args.json else
                  f"sea steer: taken at t={reply['t']:.2f} s: " +
                  " ".join(f"{k}={v:g}" for k, v in reply["targets"].items()))
        if args.get:
            state = client.get()
            print(json.dumps(state) if args.json else _table(state))
        if args.watch:
            try:
                for state in client.watch(args.every):
                    print(json.dumps(state) if args.json else _line(state), flush=True)
            except KeyboardInterrupt:
                pass
    return 0
