"""`LoopStats`: what the control loop counts and times (docs/daemon.md), from its /loop records
only, so the daemon's summary and `sea log info` on the run's log give the same figures."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LoopStats:
    """The loop's counts, built only by `add` from the loop's /loop records: the daemon's
    summary adds them as the loop runs, `sea log info` from the log, so both count the same.

    A record's phase is "start" (the cycle that reads the pose), "run" (control) or "stop"
    (the ramp-out); timing is kept for the "run" cycles only, counts for all of them."""

    cycles: int = 0  # control cycles run
    overruns: int = 0  # periods skipped after a cycle ran late
    missing_feedback: int = 0  # module-cycles without usable feedback
    implausible: int = 0  # module-cycles whose torque was beyond belief (then missing too)
    limited: int = 0  # module-cycles whose setpoint the host clamped
    module_cycles: int = 0  # module-cycles of every phase, the base of missing_feedback
    period: list = field(default_factory=list)  # s, start to start (realtime)
    execution: list = field(default_factory=list)  # s, start of cycle to setpoints computed
    lateness: list = field(default_factory=list)  # s, start minus deadline (realtime)

    def add(self, record: dict, modules: int) -> None:
        """Count one /loop record of a cycle over `modules` modules."""
        self.overruns += record.get("skipped", 0)
        self.missing_feedback += record["missing"]
        self.implausible += record.get("implausible", 0)
        self.limited += record.get("limited", 0)
        self.module_cycles += modules
        if record.get("phase", "run") != "run":
            return
        self.cycles += 1
        self.execution.append(record["execution"])
        if record.get("realtime"):
            self.lateness.append(record["lateness"])
            if record["period"]:
                self.period.append(record["period"])

    @classmethod
    def replay(cls, records) -> "LoopStats":
        """The stats of a log's /loop records, in order (the "start" record names the module
        count)."""
        stats, modules = cls(), 0
        for record in records:
            modules = record.get("modules", modules)
            stats.add(record, modules)
        return stats

    def overrun_fraction(self) -> float:
        """Periods skipped over the periods the run spanned."""
        spanned = self.cycles + self.overruns
        return self.overruns / spanned if spanned else 0.0

    def missing_fraction(self) -> float:
        return self.missing_feedback / self.module_cycles if self.module_cycles else 0.0

    def verdict(self, bound: float) -> str | None:
        """Why the run failed its rate, or None: skipped periods or missing feedback beyond
        `bound` (a fraction)."""
        if self.overrun_fraction() > bound:
            return (f"overran: {self.overruns} of {self.cycles + self.overruns} periods skipped "
                    f"({100 * self.overrun_fraction():.1f} %), above the bound of "
                    f"{100 * bound:g} % (--max-overrun-fraction)")
        if self.missing_fraction() > bound:
            return (f"feedback missing for {self.missing_feedback} of {self.module_cycles} "
                    f"module-cycles ({100 * self.missing_fraction():.1f} %), above the bound of "
                    f"{100 * bound:g} % (--max-overrun-fraction)")
        return None

    def summary(self) -> dict:
        def pct(xs, q):
            return float(np.percentile(xs, q)) * 1e6 if xs else None
        return {"cycles": self.cycles, "overruns": self.overruns,
                "missing_feedback": self.missing_feedback, "implausible": self.implausible,
                "limited": self.limited, "module_cycles": self.module_cycles,
                "execution_us_p50": pct(self.execution, 50), "execution_us_p99": pct(self.execution, 99),
                "lateness_us_p50": pct(self.lateness, 50), "lateness_us_p99": pct(self.lateness, 99),
                "period_us_p50": pct(self.period, 50), "period_us_p99": pct(self.period, 99)}
