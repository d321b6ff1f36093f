"""The soak run (docs/safety.md, "Restarting, and the soak"): hours of simulated time in
lockstep with random frame loss and a module reboot every so often, and the accounting that
says whether it went right.

The daemon runs against simulated modules that outlive it (`Session.modules`). A reboot is,
by policy (docs/safety.md), a safe stop: the module comes back DISABLED and the host never
re-enables it by itself. The soak then plays the operator and restarts the daemon, which
discovers, configures and enables the modules and ramps in from where the robot lies: that is
the documented restart a systemd unit with `Restart=on-failure` would make. Whatever else stops
the robot is a false safe stop.

What is checked (`SoakReport.problems` lists each failure in words):
- no session raised: every one returned a summary;
- every safe stop is a `tripped` naming the node just rebooted, one per reboot; no `lost`;
- every log is a finished MCAP file whose `/joints` count equals the session's control cycles,
  with a start event and an ending event;
- every fault is accounted for: the host's missing feedback equals the FEEDBACK frames the
  faults dropped, its configuration retries equal the CONFIG_RSP frames dropped, and it saw no
  stale, duplicate or invalid feedback (none was injected).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from controller.registry import build
from sim.module.faults import Fault
from sim.bus.inprocess import pair
from sim import worlds
from sim.world.robots import ROBOTS
from sim.bus.server import SimulatedModules

from ..daemon.embedded import Embedded
from ..daemon.loop import ENDINGS
from ..daemon.session import Session, run_session
from ..logs.reader import is_finished, read_messages



@dataclass
class SoakReport:
    simulated_s: float
    wall_s: float
    sessions: list[dict] = field(default_factory=list)  # one summary each (log checks added)
    reboots: list[tuple[float, int]] = field(default_factory=list)  # (time, node) injected
    frames_lost: dict = field(default_factory=dict)  # by frame kind, from the faults
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def figures(self) -> dict:
        loops = [s["loop"] for s in self.sessions if "loop" in s]  # not for a failed setup
        drivers = [s["driver"] for s in self.sessions if "driver" in s]
        return {
            "simulated_s": round(self.simulated_s, 2), "wall_s": round(self.wall_s, 1),
            "realtime_factor": round(self.simulated_s / self.wall_s, 2),
            "sessions": len(self.sessions), "reboots": len(self.reboots),
            "safe_stops": sum(s["exit"] == 1 for s in self.sessions),
            "false_safe_stops": sum(s["exit"] == 1 and not s.get("expected_stop")
                                    for s in self.sessions),
            "cycles": sum(lp["cycles"] for lp in loops),
            "missing_feedback": sum(lp["missing_feedback"] for lp in loops),
            "config_retries": sum(d["config_retries"] for d in drivers),
            "frames_lost": self.frames_lost,
            "log_bytes": sum(s.get("log_bytes", 0) for s in self.sessions),
            "problems": self.problems,
        }


def reboot_plan(total: float, every: float, n_modules: int) -> list[tuple[float, int]]:
    """(time, node): one reboot each `every` s, walking down the body (nodes 3, 8, 13, ...)."""
    if not every > 0 or not total > 0:
        raise ValueError(f"the soak's length and reboot interval must be positive, got "
                         f"{total} and {every}")
    times = [every * k for k in range(1, int(total / every) + 1) if every * k < total]
    return [(t, 1 + (2 + 5 * k) % n_modules) for k, t in enumerate(times)]


def soak(total: float = 3600.0, *, loss: float = 0.01, reboot_every: float = 600.0,
         world: str = "ideal", controller: str = "three-windows", rate: float = 100.0,
         seed: int = 1, out: str | Path = "soak", can_log: bool = True,
         progress=None) -> SoakReport:
    """Run the soak for `total` s of simulated time; logs go to `out`/session-NNN.mcap."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    spec = ROBOTS["snake18"]
    plan = reboot_plan(total, reboot_every, spec.n_modules)
    faults = [Fault("drop", None, loss)] if loss > 0 else []
    faults += [Fault("reboot", (node,), 1.0, t, t + 1e-9) for t, node in plan]
    backend = worlds.build(world, spec)
    modules = pair(lambda end: SimulatedModules(end, spec, backend=backend, rate=rate,
                                                mode="lockstep", faults=faults,
                                                fault_seed=seed))
    host, sim = modules
    report = SoakReport(0.0, 0.0, reboots=plan)
    t_wall = time.perf_counter()
    try:
        while sim.backend.time < total - 1.0 / rate:
            remaining = total - sim.backend.time
            ramp = min(2.0, remaining / 4)
            duration = max(1.0 / rate, remaining - 2 * ramp)
            log = out / f"session-{len(report.sessions):03d}.mcap"
            t_start = sim.backend.time
            summary = run_session(Session(build(controller), sim=Embedded(world, running=modules),
                                          rate=rate, duration=duration, ramp=ramp,
                                          log=str(log), can_log=can_log))
            summary["started_s"], summary["ended_s"] = t_start, sim.backend.time
            report.sessions.append(summary)
            _check_session(report, summary, log, plan)
            if progress:
                progress(report, summary)
            if summary["exit"] == 1 and not summary.get("expected_stop"):
                break  # a false safe stop: the soak has failed, say so rather than go on
    finally:
        host.shutdown()
    report.simulated_s = sim.backend.time
    report.wall_s = time.perf_counter() - t_wall
    report.frames_lost = dict(sim.faults.dropped) if sim.faults else {}
    _check_totals(report, sim, total)
    return report


def _check_session(report: SoakReport, s: dict, log: Path, plan) -> None:
    where = f"session {len(report.sessions) - 1} ({s['started_s']:.2f}..{s['ended_s']:.2f} s)"
    rebooted = [node for t, node in plan if s["started_s"] <= t <= s["ended_s"] + 1e-6]
    if "loop" not in s:  # discovery or configuration failed: the daemon never ran
        s["expected_stop"] = False
        report.problems.append(f"{where}: {s['reason']}: a false safe stop")
        return
    if s["exit"] == 1:
        expected = f"module(s) [{rebooted[0]}] tripped" if len(rebooted) == 1 else None
        s["expected_stop"] = s["reason"] == expected
        if not s["expected_stop"]:
            report.problems.append(f"{where}: stopped with {s['reason']!r}, reboots in it "
                                   f"{rebooted}: a false safe stop")
    elif rebooted:
        report.problems.append(f"{where}: finished although node(s) {rebooted} rebooted in it")
    if not is_finished(log):
        report.problems.append(f"{where}: {log.name} is not a finished MCAP file")
    s["log_bytes"] = log.stat().st_size
    joints, events = 0, []
    for topic, _, message in read_messages(log, {"/joints", "/events"}):
        if topic == "/joints":
            joints += message.get("phase", "run") == "run"  # the ramp-out has its own
        elif topic == "/events":
            events.append(message["kind"])
    if joints != s["loop"]["cycles"]:
        report.problems.append(f"{where}: {joints} /joints messages for "
                               f"{s['loop']['cycles']} control cycles")
    run = events[next((i for i, e in enumerate(events) if e != "imu"), len(events)):]
    if not run or run[0] != "start" or run[-1] not in ENDINGS:  # after the IMUs' setup
        report.problems.append(f"{where}: events {events} do not start and end the run")


def _check_totals(report: SoakReport, sim, total: float) -> None:
    f = report.figures()
    lost = report.frames_lost
    if report.simulated_s < total - 2.0 / sim.rate:
        report.problems.append(f"simulated {report.simulated_s:.2f} s of {total:g}")
    if f["missing_feedback"] != lost.get("FEEDBACK", 0):
        report.problems.append(f"the host missed {f['missing_feedback']} feedbacks, the faults "
                               f"dropped {lost.get('FEEDBACK', 0)}")
    if f["config_retries"] != lost.get("CONFIG_RSP", 0):
        report.problems.append(f"the host retried {f['config_retries']} configuration requests, "
                               f"the faults dropped {lost.get('CONFIG_RSP', 0)} answers")
    fired = sim.faults.counts["reboot"] if sim.faults else 0
    if fired != len(report.reboots):
        report.problems.append(f"{fired} reboots happened of {len(report.reboots)} planned")
    stops = sum(s.get("expected_stop", False) for s in report.sessions)
    if stops != len(report.reboots):
        report.problems.append(f"{stops} expected safe stops for {len(report.reboots)} reboots")
    for key in ("stale_feedback", "duplicate_feedback", "invalid_frames"):
        n = sum(s["driver"][key] for s in report.sessions if "driver" in s)
        if n:
            report.problems.append(f"{n} {key.replace('_', ' ')}, none injected")
