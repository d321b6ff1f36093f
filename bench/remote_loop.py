"""Benchmark of the realtime loop across processes without SocketCAN (issue 15).

    python bench/remote_loop.py [--seconds 60] [--rates 100 200] [--world ideal]
                                [--transports remote cannelloni] [--json]

For each rate and transport, `sea sim --mode realtime` serving the modules and `sea control
--realtime` for `--seconds` of control, each its own process, as docs/daemon.md's recipes run
them:
- remote: through `sea bus hub` (python-can-remote's websocket hub) on 127.0.0.1, a third
  process (`--bus remote:ws://...`);
- cannelloni: `sea sim --bus cannelloni-server:127.0.0.1:0` and `sea control --bus
  cannelloni:...`, cannelloni's TCP stream straight between the two.

Reported: the rate the loop kept (control cycles over the control time), lateness p99, periods
skipped, module-cycles without feedback, the round trip (execution p50), and whether a module
was lost (the run's reason). The baseline, measured in the same invocation at the same rate:
`sea control --sim WORLD --realtime`, the loop on the embedded simulator in one process.
"""

from __future__ import annotations

import argparse
import json
import platform
import socket
import subprocess
import sys
import time

SEA = [sys.executable, "-m", "tools.cli"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _control(args: list[str], seconds: float, rate: float) -> dict:
    done = subprocess.run([*SEA, "control", *args, "--realtime", "--rate", str(rate),
                           "--duration", str(seconds), "--ramp", "1", "--json", "--quiet"],
                          capture_output=True, text=True, timeout=seconds + 120)
    lines = done.stdout.strip().splitlines()
    if not lines:
        raise RuntimeError(f"sea control printed nothing: {done.stderr.strip()}")
    s = json.loads(lines[-1])
    if "loop" not in s:
        raise RuntimeError(f"sea control did not start: {s['reason']}")
    loop = s["loop"]
    control = s["control_time_s"] - s["ramp_s"]
    return {"exit": s["exit"], "reason": s["reason"], "wall_s": s["wall_s"],
            "kept_rate_hz": round(loop["cycles"] / (control + s["ramp_s"]), 2),
            "cycles": loop["cycles"], "overruns": loop["overruns"],
            "missing_feedback": loop["missing_feedback"], "module_cycles": loop["module_cycles"],
            "lateness_us_p99": loop["lateness_us_p99"], "execution_us_p50": loop["execution_us_p50"],
            "lost": s["reason"].startswith("lost")}


def _serve(bus: str, rate: float, world: str) -> tuple[subprocess.Popen, str]:
    """`sea sim` serving on `bus`, started, and the first line it printed."""
    where = [] if world == "ideal" else ["--world", world]  # ideal: sea sim's default
    sim = subprocess.Popen([*SEA, "sim", "--bus", bus, "--mode", "realtime", "--rate",
                            str(rate), *where], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    return sim, sim.stdout.readline()  # "serving 18 modules ...": once they have booted


def _stop(*procs: subprocess.Popen | None) -> None:
    for p in procs:
        if p is not None:
            p.terminate()
            p.wait(timeout=10)


def cannelloni(rate: float, seconds: float, world: str) -> dict:
    """`sea sim` as a cannelloni TCP server, `sea control` its client: two processes."""
    sim, ready = _serve("cannelloni-server:127.0.0.1:0", rate, world)
    try:
        if "--bus cannelloni:" not in ready:
            raise RuntimeError(f"sea sim did not start: {ready!r}")
        return _control(["--bus", ready.split("--bus ")[1].split(")")[0]], seconds, rate)
    finally:
        _stop(sim)


def remote(rate: float, seconds: float, world: str) -> dict:
    """The three processes of the README's hub recipe, realtime."""
    port = _free_port()
    spec = f"remote:ws://127.0.0.1:{port}"
    hub = subprocess.Popen([*SEA, "bus", "hub", "--port", str(port)], stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    sim = None
    try:
        hub.stdout.readline()  # "serving ...": it listens
        sim, _ = _serve(spec, rate, world)
        return _control(["--bus", spec], seconds, rate)
    finally:
        _stop(sim, hub)


TRANSPORTS = {"remote": remote, "cannelloni": cannelloni}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0, help="seconds of control per run")
    ap.add_argument("--rates", type=float, nargs="+", default=[100.0, 200.0])
    ap.add_argument("--world", default="ideal", help="the simulated modules' world")
    ap.add_argument("--transports", nargs="+", choices=sorted(TRANSPORTS),
                    default=["remote", "cannelloni"])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = {"machine": f"{platform.python_implementation()} {platform.python_version()}",
           "seconds": args.seconds, "world": args.world, "runs": {}}
    for rate in args.rates:
        t0 = time.perf_counter()
        run = {"embedded": _control(["--sim", args.world], args.seconds, rate)}
        for name in args.transports:
            run[name] = TRANSPORTS[name](rate, args.seconds, args.world)
        run["bench_wall_s"] = round(time.perf_counter() - t0, 1)
        out["runs"][str(rate)] = run
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(f"realtime loop across processes (sea sim, sea control), world {args.world}, "
          f"{args.seconds:g} s of control ({out['machine']})")
    for rate, r in out["runs"].items():
        for kind in ("embedded", *args.transports):
            x = r[kind]
            print(f"  {float(rate):5.0f} Hz {kind:10s}: kept {x['kept_rate_hz']:.1f} Hz, lateness "
                  f"p99 {x['lateness_us_p99']:.0f} us, round trip p50 "
                  f"{x['execution_us_p50'] / 1000:.2f} ms, {x['overruns']} periods skipped, "
                  f"{x['missing_feedback']} of {x['module_cycles']} feedbacks missing, "
                  f"{'LOST' if x['lost'] else 'no module lost'} (exit {x['exit']})")


if __name__ == "__main__":
    main()
