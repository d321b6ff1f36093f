"""How far a gait got: section VI's cycles per metre, measured so that the body's own
oscillation is not counted as travel.

Section VI divides the cycles (nominal waves passed head to tail) by "the total distance
traveled during a trial, measured in terms of the integral of arc length". The centre of mass
of an undulating body draws a loop within every wave period, so the arc length of its path
sampled at the control rate counts that loop as travel: a snake thrashing in place then
scores best, the opposite of what the paper's metric is for ("controllers that result in the
robot frequently thrashing in place therefore have a high value").

So the path is sampled **once per nominal wave period**, 2 pi / |omega|, from the end of the
ramp-in (where the gait first has its nominal amplitude). A steady periodic oscillation
returns to the same place once a period, so it drops out whatever its shape, and what is left
is the drift of the period-averaged body. Only whole periods count: a partial one would add up
to a loop's worth of oscillation. The distance is the arc length of those samples, cycles are
the whole periods measured, and cycles per metre is their ratio.

Beside it: the net displacement and the progress along the board's entry direction over the
same periods, the raw path length at the sample rate (to show what the old metric counted),
and stalls. A period is *stalled* when the centre of mass moved less than `STALL_FRACTION` of
the body's length over it (moving backwards is not a stall: it is motion in the wrong
direction, and the experiments report it as backing out). A trial is *stalled* when its last
`STALL_PERIODS` periods together moved less than `STALL_PERIODS` x that.

Distances are in the plane of the floor (x, y): on the 3-D worlds too, so the planar and 3-D
figures mean the same thing.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

STALL_FRACTION = 0.01  # of the body length per wave period: 1.15 cm for the 18-module snake
STALL_PERIODS = 3  # about 19 s at omega = 1


@dataclass(frozen=True)
class Progress:
    """One trial's movement, over `cycles` whole nominal wave periods from `measured_from_s`."""

    wave_period_s: float
    measured_from_s: float
    cycles: int  # whole wave periods measured: nominal waves passed head to tail
    distance_m: float | None  # arc length of the path sampled once per period
    cycles_per_m: float | None  # cycles / distance_m (section VI's metric)
    displacement_m: list[float]  # net (dx, dy) over the periods measured
    progress_m: float | None  # net displacement along the entry direction
    path_length_m: float  # arc length at the sample rate, start_s to the end: counts the
    #   body's oscillation, for comparison only
    stalled_periods: int  # periods that moved less than STALL_FRACTION body lengths
    stalled: bool  # the last STALL_PERIODS periods together moved less than that many

    @property
    def stalled_fraction(self) -> float | None:
        return self.stalled_periods / self.cycles if self.cycles else None

    def as_dict(self) -> dict:
        out = asdict(self)
        out["stalled_fraction"] = self.stalled_fraction
        return out


def wave_period(omega: float) -> float | None:
    """The nominal wave period 2 pi / |omega|, s (None for a static shape)."""
    return 2 * math.pi / abs(omega) if omega else None


def measure(t, path, period: float, *, start: float = 0.0, body_length: float,
            direction=(1.0, 0.0)) -> Progress:
    """The movement of a path sampled at times `t` (s; increasing) at points `path` ((n, 2)
    or (n, 3) m; only x and y are used), over whole periods of `period` s from `start`.
    `direction` is the board's entry direction (unit vector in the floor's plane)."""
    t = np.asarray(t, dtype=float)
    xy = np.asarray(path, dtype=float)[:, :2]
    if t.ndim != 1 or len(t) != len(xy) or len(t) < 1:
        raise ValueError(f"need one time per sample, got {t.shape} and {xy.shape}")
    if not period > 0 or not math.isfinite(period):
        raise ValueError(f"the wave period must be positive and finite, not {period}")
    if not body_length > 0:
        raise ValueError(f"the body length must be positive, not {body_length}")
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u)
    periods = int(math.floor((t[-1] - start) / period + 1e-9)) if t[-1] >= start else 0
    inside = t >= start - 1e-12
    raw = xy[inside]
    path_length = float(np.linalg.norm(np.diff(raw, axis=0), axis=1).sum()) if len(raw) else 0.0
    if periods < 1:
        return Progress(period, start, 0, None, None, [0.0, 0.0], None, path_length, 0, False)
    samples = period_samples(t, xy, period, start, periods)
    steps = np.diff(samples, axis=0)
    lengths = np.linalg.norm(steps, axis=1)
    distance = float(lengths.sum())
    threshold = STALL_FRACTION * body_length
    last = samples[-1] - samples[max(0, periods - STALL_PERIODS)]
    stalled = periods >= STALL_PERIODS and float(np.linalg.norm(last)) < STALL_PERIODS * threshold
    net = samples[-1] - samples[0]
    return Progress(period, start, periods, distance,
                    periods / distance if distance > 0 else None, net.tolist(),
                    float(net @ u), path_length, int((lengths < threshold).sum()), stalled)


def period_samples(t, path, period: float, start: float = 0.0,
                   periods: int | None = None) -> np.ndarray:
    """(periods + 1, 2) points of a path (x, y) at `start` and every whole `period` after it, up
    to the last sample's time: what `measure` measures between (`periods`: how many; all
    that fit by default)."""
    t = np.asarray(t, dtype=float)
    xy = np.asarray(path, dtype=float)[:, :2]
    if periods is None:
        periods = int(math.floor((t[-1] - start) / period + 1e-9)) if len(t) and \
            t[-1] >= start else -1
    at = start + period * np.arange(periods + 1)
    return np.stack([np.interp(at, t, xy[:, 0]), np.interp(at, t, xy[:, 1])], axis=1)


def describe(p: dict) -> str:
    """One line of a `Progress.as_dict()` (or a summary holding its keys), for people."""
    if not p["cycles"]:
        return (f"progress: not one whole wave period ({p['wave_period_s']:.2f} s) from "
                f"{p['measured_from_s']:g} s on; path length {p['path_length_m']:.3f} m")
    cpm = f"{p['cycles_per_m']:.2f}" if p["cycles_per_m"] else "-"
    stall = "STALLED, " if p["stalled"] else ""
    return (f"progress {p['progress_m']:+.3f} m ({stall}net {math.hypot(*p['displacement_m']):.3f}"
            f" m, distance {p['distance_m']:.3f} m over {p['cycles']} cycles, {cpm} cycles per"
            f" metre; {p['stalled_periods']} stalled; path length {p['path_length_m']:.3f} m)")
