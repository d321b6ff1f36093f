"""Benchmark of the realtime control loop (issue 5).

    python bench/loop.py [--seconds 60] [--rates 200 500] [--world pegs:1] [--json]

For each rate, `sea control --sim WORLD --realtime` runs the three-window controller against
the embedded simulator (planar world, simulated modules on an in-process virtual bus) for
`--seconds` of control, once without a log and once writing the MCAP log (all channels,
raw frames included). Reported: p50 / p99 lateness of each cycle's start against its absolute
deadline, overruns (periods skipped), p50 / p99 execution time (cycle start to setpoints
computed: feedback wait included) and the daemon process's CPU per cycle (the loop, the driver's
receiver and the simulator; since issue 15 the log writer is a process of its own, whose CPU
is not in it: `time.process_time` counts this process only).

Baselines, measured in the same invocation:
- for logging, the run without a log at the same rate;
- for lateness and overruns, a bare loop that only sleeps to the same absolute deadlines at
  the same rate for the same time (the machine's own scheduling, with no bus, simulator or
  controller).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from tools.daemon.pacing import sleep_until
from tools.cli import main as sea


def bare_loop(rate: float, seconds: float) -> dict:
    """Sleep to each absolute deadline and do nothing: how late the machine alone wakes us."""
    dt = 1.0 / rate
    t0 = time.perf_counter()
    late = []
    k = 0
    while k * dt < seconds:
        deadline = t0 + k * dt
        sleep_until(deadline)
        now = time.perf_counter()
        late.append(now - deadline)
        k += max(1, int((now - deadline) // dt) + 1) if now - deadline > dt else 1
    late = np.array(late)
    return {"wakeups": len(late), "lateness_us_p50": float(np.percentile(late, 50) * 1e6),
            "lateness_us_p99": float(np.percentile(late, 99) * 1e6),
            "lateness_us_max": float(late.max() * 1e6),
            "later_than_a_period": int((late > dt).sum())}


def one_run(rate: float, seconds: float, world: str, log: Path | None) -> dict:
    # a watchdog and loss window that outlast this VM's stalls, so every run lasts the full time
    argv = ["control", "--sim", world, "--realtime", "--rate", str(rate), "--duration",
            str(seconds), "--ramp", "1", "--watchdog-ms", "1000", "--lost-after", str(int(rate)),
            "--json"] + (["--log", str(log)] if log else [])
    out = io.StringIO()
    cpu0 = time.process_time()
    with contextlib.redirect_stdout(out):
        code = sea(argv)
    cpu = time.process_time() - cpu0
    summary = json.loads(out.getvalue().strip().splitlines()[-1])
    loop = summary["loop"]
    return {"exit": code, "reason": summary["reason"], "cycles": loop["cycles"],
            "expected_periods": int(round((seconds + 1) * rate)), "overruns": loop["overruns"],
            "missing_feedback": loop["missing_feedback"],
            "lateness_us_p50": loop["lateness_us_p50"], "lateness_us_p99": loop["lateness_us_p99"],
            "execution_us_p50": loop["execution_us_p50"], "execution_us_p99": loop["execution_us_p99"],
            "cpu_us_per_cycle": cpu / max(1, loop["cycles"]) * 1e6,
            "log_bytes": log.stat().st_size if log else 0}


def _print_run(label: str, x: dict, period_us: float) -> None:
    print(f"{label}: lateness p50 {x['lateness_us_p50']:7.1f} us, p99 "
          f"{x['lateness_us_p99']:8.1f} us ({100 * x['lateness_us_p99'] / period_us:.0f}"
          f" % of the period); overruns {x['overruns']}; execution p50 "
          f"{x['execution_us_p50']:6.0f} us, p99 {x['execution_us_p99']:6.0f} us; CPU "
          f"{x['cpu_us_per_cycle']:6.0f} us/cycle; missing {x['missing_feedback']}; "
          f"{x['reason']} (exit {x['exit']}) after {x['cycles']} cycles + "
          f"{x['overruns']} skipped of {x['expected_periods']} periods")



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--rates", type=float, nargs="+", default=[200.0, 500.0])
    ap.add_argument("--world", default="pegs:1")
    ap.add_argument("--repeats", type=int, default=2, help="no-log / log pairs per rate")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    result = {"machine": f"{platform.python_implementation()} {platform.python_version()}, "
                         f"{platform.machine()}", "seconds": args.seconds, "world": args.world,
              "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for rate in args.rates:
            bare = bare_loop(rate, args.seconds)
            pairs = []
            for i in range(args.repeats):  # alternate, so drift in the VM's load hits both
                plain = one_run(rate, args.seconds, args.world, None)
                logged = one_run(rate, args.seconds, args.world, Path(tmp) / f"r{rate:g}-{i}.mcap")
                logged["execution_p50_vs_no_log"] = (logged["execution_us_p50"]
                                                     / plain["execution_us_p50"])
                logged["cpu_vs_no_log"] = logged["cpu_us_per_cycle"] / plain["cpu_us_per_cycle"]
                pairs.append({"no_log": plain, "log": logged})
            result["runs"][f"{rate:g}"] = {"bare_loop": bare, "pairs": pairs,
                                           "period_us": 1e6 / rate}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"realtime loop, {args.seconds:g} s of control per run, --sim {args.world} "
          f"({result['machine']})")
    for rate, r in result["runs"].items():
        b = r["bare_loop"]
        print(f"  {rate:>4s} Hz bare loop: lateness p50 {b['lateness_us_p50']:7.1f} us, p99 "
              f"{b['lateness_us_p99']:8.1f} us, max {b['lateness_us_max'] / 1e3:.1f} ms; "
              f"{b['later_than_a_period']} wake-ups later than a period")
        for i, pair in enumerate(r["pairs"]):
            for name in ("no_log", "log"):
                _print_run(f"  {rate:>4s} Hz {name:6s} #{i + 1}", pair[name], r["period_us"])
            lg = pair["log"]
            print(f"        logging #{i + 1}: execution p50 x{lg['execution_p50_vs_no_log']:.2f}, "
                  f"CPU x{lg['cpu_vs_no_log']:.2f}, {lg['log_bytes'] / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
