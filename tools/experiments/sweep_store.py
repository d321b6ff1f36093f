"""A sweep's results store (`results.csv`, tools.experiments.store): its parameter columns (the
grid's axes among them) and its metric columns. The report reads it without the simulator."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .store import ResultStore


@dataclass(frozen=True)
class Axis:
    name: str
    about: str
    low: float  # values must lie in (low, high]
    high: float


AXES = {a.name: a for a in (
    Axis("spacing", "random board's mean peg spacing, m", 0.088, 2.0),
    Axis("peg_radius", "peg radius, m", 0.0, 0.1),
    Axis("peg_friction", "sleeve-to-peg Coulomb friction", -1e-12, 2.0),
    Axis("ground_friction", "ground Coulomb friction", 0.0, 2.0),
)}
METRICS = ("outcome", "end", "exit", "time_s", "cycles", "progress_m", "progress_per_cycle_m",
           "distance_m", "cycles_per_m", "path_length_m", "stalled_fraction", "stalled",
           "peak_torque_nm", "time_at_torque_limit")
PARAMS = ("controller", "seed", "time", *AXES, "constants", "physics", "contact_time", "heading")


def results(folder: str | Path) -> ResultStore:
    """The results store of a sweep (or a tuning run) in `folder`."""
    return ResultStore(Path(folder) / "results.csv", PARAMS, METRICS)
