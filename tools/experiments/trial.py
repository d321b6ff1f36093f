"""One trial: plain data (the experiment's name, a key, JSON-able parameters, an output
folder), run in whatever process holds it (`run_one`), its `Outcome` the only thing that comes
back (`run_timed`), so the local pool and Ray (runner.py, ray_engine.py) run the same trials."""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field
from typing import Any

current: list[str] = []  # the trial this process runs, for its progress ticks


@dataclass(frozen=True)
class Trial:
    experiment: str  # module name in tools.experiments
    key: str  # unique within the experiment: "three-windows/seed1000"
    params: dict[str, Any] = field(default_factory=dict)
    out: str = "."  # folder for this trial's files
    seconds: float = 0.0  # simulated seconds it plans to run (the progress bar's share)


class TrialError(RuntimeError):
    """A trial failed while running: not a usage error, whatever it raised inside."""


def run_one(trial: Trial) -> dict:
    """Run one trial in this process: the experiment module's `run(trial)`."""
    module = importlib.import_module(f"tools.experiments.{trial.experiment}")
    current.append(trial.key)
    try:
        return module.run(trial)
    except Exception as exc:
        raise TrialError(f"trial {trial.experiment} {trial.key} failed: {exc!r}") from exc
    finally:
        current.pop()


@dataclass(frozen=True)
class Outcome:
    """What came back from one trial: its result, or the error it raised (as text, so that
    it crosses any engine's boundary), and its wall time."""
    result: dict | None
    error: str | None
    wall_s: float


def run_timed(trial: Trial) -> Outcome:
    """`run_one` in a worker of any engine, the error caught there."""
    t0 = time.perf_counter()
    try:
        result, error = run_one(trial), None
    except TrialError as exc:
        cause = exc.__cause__
        result, error = None, " ".join(f"{type(cause).__name__}: {cause}".split())
    return Outcome(result, error, time.perf_counter() - t0)
