"""Soak test (docs/safety.md, "Restarting, and the soak"): one hour of simulated time in
lockstep, 1 % random loss of every frame the modules send, a module reboot every ten
minutes.

    python bench/soak.py [--hours 1] [--loss 0.01] [--reboot-every 600] [--world ideal]
                         [--out DIR] [--json]

The run and its checks are `tools.experiments.soak` (the CI runs a one-minute variant of it in
tests/test_soak.py). Reported: simulated and wall time, sessions (the daemon is restarted after
each reboot's safe stop, as the documented policy has it), safe stops and false ones, cycles,
frames lost by kind against what the host counted, log size, peak memory after the baseline and
after the soak (a leak would show as growth), and any problem found.

Baseline, measured in the same invocation: the same daemon on the same world for
`--baseline` s of simulated time without faults, for the soak's speed as a ratio.

The expected number of false "lost module" stops under the policy (lost after L cycles without
usable feedback, L = 5 at 100 Hz) is N x rate x T x p^L: 18 x 100 x 3600 x 0.01^5 = 6.5e-4
in an hour. With L = 3 it would be 6.5: why the policy follows the modules' watchdog.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

from tools.daemon.config import default_lost_after
from tools.daemon.session import default_watchdog_ms
from tools.experiments.soak import soak


def rss_now_mb() -> float:
    """Resident memory now (Linux /proc), MB."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hours", type=float, default=1.0)
    p.add_argument("--loss", type=float, default=0.01)
    p.add_argument("--reboot-every", type=float, default=600.0, help="s of simulated time")
    p.add_argument("--world", default="ideal")
    p.add_argument("--rate", type=float, default=100.0)
    p.add_argument("--baseline", type=float, default=60.0, help="s, fault-free run")
    p.add_argument("--out", default=None, help="keep the logs here (default: a temporary dir)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    total = args.hours * 3600.0
    work = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="soak-"))

    base = soak(args.baseline, loss=0.0, reboot_every=2 * args.baseline, world=args.world,
                rate=args.rate, out=work / "baseline")
    rss_base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # MB, peak so far
    t0 = time.perf_counter()

    rss_sessions: list[float] = []

    def progress(report, s) -> None:
        rss_sessions.append(round(rss_now_mb(), 1))
        print(f"  {s['ended_s']:8.1f} s simulated, {time.perf_counter() - t0:6.0f} s wall: "
              f"{s['reason']} (missing {s['loop']['missing_feedback']}), memory "
              f"{rss_sessions[-1]:.0f} MB", file=sys.stderr, flush=True)

    run = soak(total, loss=args.loss, reboot_every=args.reboot_every, world=args.world,
               rate=args.rate, out=work / "soak", progress=progress)
    rss_soak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    lost_after = default_lost_after(args.rate, default_watchdog_ms(args.rate))
    expected = 18 * args.rate * total * args.loss ** lost_after
    result = {"machine": platform.machine(), "python": platform.python_version(),
              "world": args.world, "rate": args.rate, "loss": args.loss,
              "reboot_every_s": args.reboot_every, "lost_after": lost_after,
              "expected_false_stops": expected, "baseline": base.figures(),
              "soak": run.figures(), "peak_rss_mb_after_baseline": round(rss_base, 1),
              "peak_rss_mb_after_soak": round(rss_soak, 1), "rss_mb_after_each_session":
              rss_sessions,
              "speed_vs_baseline": round(run.figures()["realtime_factor"]
                                         / base.figures()["realtime_factor"], 3)}
    if not args.out:
        shutil.rmtree(work)
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        f, b = result["soak"], result["baseline"]
        print(f"soak: {f['simulated_s']:.0f} s simulated in {f['wall_s']:.0f} s wall "
              f"(x{f['realtime_factor']}; fault-free baseline x{b['realtime_factor']}, ratio "
              f"{result['speed_vs_baseline']})")
        print(f"  {f['sessions']} sessions, {f['reboots']} reboots, {f['safe_stops']} safe "
              f"stops, {f['false_safe_stops']} false (expected {expected:.1e} under the policy, "
              f"lost after {lost_after} cycles)")
        print(f"  {f['cycles']} cycles; frames lost {f['frames_lost']}; host: missing feedback "
              f"{f['missing_feedback']}, configuration retries {f['config_retries']}")
        print(f"  peak memory {rss_soak:.0f} MB after the soak, {rss_base:.0f} MB after the "
              f"baseline (x{rss_soak / rss_base:.2f}); resident after each session "
              f"{rss_sessions} MB")
        print(f"  logs {f['log_bytes'] / 1e6:.0f} MB; problems: {f['problems'] or 'none'}")
    return 0 if run.ok and base.ok else 1


if __name__ == "__main__":
    sys.exit(main())
