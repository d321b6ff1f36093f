"""Which way a snake went, and why it left a pile by a side: its heading's random walk.

On a floor with no preferred direction nothing holds a snake's heading: every rock that turns
its head turns the body, and the body goes where its head points. Over a pile the heading
wanders like a random walk in the distance travelled, and a body that must cross a pile of
length L without leaving its sides (half-width w) needs that walk to stay small. This module
measures the walk from a run's ground truth, splits the sideways movement into the part that
came from turning and the part that came from being shoved sideways, and says how likely a
heading walk of that size is to stay within the sides over the length, so a pile's over-count
can be checked against a second, independent figure.

The heading is the body's axis: the circular mean of its segments' directions (tail to head)
in the floor's plane. A gait's own oscillation swings that axis once a period (the caterpillar's
sway, at half the wave's frequency, once every two), so the axis and the centre of mass are
averaged over windows of two nominal wave periods from the end of the ramp-in, whole windows
only, as sim.world.progress samples once a period.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

WINDOW_PERIODS = 2  # nominal wave periods a window: the caterpillar's sway repeats every two


def body_axis(positions: np.ndarray) -> float:
    """The body's heading in the floor's plane, rad: the circular mean of the directions of
    its segments, each from module i + 1 to module i (module 0 is the head)."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[0] < 2 or p.shape[1] < 2:
        raise ValueError(f"need two or more module positions, got shape {p.shape}")
    d = p[:-1, :2] - p[1:, :2]
    return float(np.angle(np.sum(np.exp(1j * np.arctan2(d[:, 1], d[:, 0])))))


@dataclass(frozen=True)
class HeadingWalk:
    """One run's heading walk over `windows` whole windows of WINDOW_PERIODS periods."""

    windows: int
    length_m: float  # the window-mean path's arc length
    heading_change_deg: float  # last window's heading less the first's (unwrapped)
    diffusion_deg2_per_m: float | None  # sum of squared heading steps per metre of path
    lateral_m: float  # the window means' sideways (y) movement, first window to last
    lateral_turned_m: float  # the part of it made by travelling along a turned axis
    lateral_slipped_m: float  # the part made by moving across the axis (shoved sideways)

    def as_dict(self) -> dict:
        return asdict(self)


def walk(t, axis, xy, period: float, *, start: float = 0.0) -> HeadingWalk:
    """The heading walk of samples at times `t` (s), body axes `axis` (rad, from body_axis)
    and centres of mass `xy` ((n, 2) m), over whole windows of WINDOW_PERIODS x `period` s
    from `start`. The sideways movement splits exactly: for each step d between window means
    at mid-heading psi, d_y = (d . u) sin psi + (u x d) cos psi, u = (cos psi, sin psi)."""
    t = np.asarray(t, dtype=float)
    axis = np.asarray(axis, dtype=float)
    xy = np.asarray(xy, dtype=float)[:, :2]
    if t.ndim != 1 or len(t) != len(axis) or len(t) != len(xy):
        raise ValueError(f"need one time, axis and position per sample, got {t.shape}, "
                         f"{axis.shape} and {xy.shape}")
    if not period > 0 or not math.isfinite(period):
        raise ValueError(f"the wave period must be positive and finite, not {period}")
    span = WINDOW_PERIODS * period
    k = np.floor((t - start) / span).astype(int)
    whole = int(np.floor((t[-1] - start) / span)) if len(t) else 0  # windows that ended
    heads, centres = [], []
    for w in range(whole):
        inside = k == w
        if not inside.any():
            continue
        heads.append(float(np.angle(np.mean(np.exp(1j * axis[inside])))))
        centres.append(xy[inside].mean(axis=0))
    if len(heads) < 2:
        return HeadingWalk(len(heads), 0.0, 0.0, None, 0.0, 0.0, 0.0)
    psi = np.unwrap(np.array(heads))
    step = np.diff(np.array(centres), axis=0)
    mid = (psi[1:] + psi[:-1]) / 2
    u = np.column_stack([np.cos(mid), np.sin(mid)])
    along = np.sum(step * u, axis=1)
    across = u[:, 0] * step[:, 1] - u[:, 1] * step[:, 0]
    length = float(np.hypot(step[:, 0], step[:, 1]).sum())
    turned = float(np.sum(along * np.sin(mid)))
    slipped = float(np.sum(across * np.cos(mid)))
    diffusion = float(np.sum(np.degrees(np.diff(psi)) ** 2) / length) if length > 0 else None
    return HeadingWalk(len(heads), round(length, 4), round(float(np.degrees(psi[-1] - psi[0])), 2),
                       None if diffusion is None else round(diffusion, 2),
                       round(turned + slipped, 4), round(turned, 4), round(slipped, 4))


def chance_within(diffusion_deg2_per_m: float, half_width: float, length: float, *,
                  trials: int = 4000, steps: int = 220, seed: int = 0) -> float:
    """How often a body that starts on the centre line, heading along it, travels `length` m
    without its sideways offset reaching `half_width` m, when its heading does a random walk
    of `diffusion_deg2_per_m` (variance per metre) and nothing else moves it sideways:
    y' = sin(psi), psi a Brownian motion in the distance. Monte Carlo, seeded."""
    if not diffusion_deg2_per_m >= 0 or not half_width > 0 or not length > 0:
        raise ValueError("need diffusion >= 0, half_width > 0 and length > 0, got "
                         f"{diffusion_deg2_per_m}, {half_width}, {length}")
    dx = length / steps
    rng = np.random.default_rng(seed)
    sd = math.radians(math.sqrt(diffusion_deg2_per_m * dx))
    psi = np.cumsum(rng.normal(0.0, sd, size=(trials, steps)), axis=1)
    y = np.cumsum(np.sin(psi) * dx, axis=1)
    return float(np.mean(np.abs(y).max(axis=1) < half_width))


def diffusion_for(chance: float, half_width: float, length: float) -> float:
    """The heading diffusion (deg^2 per m) at which chance_within gives `chance`: the largest
    heading walk that still crosses that often (bisection on a log scale, to 1 %)."""
    if not 0 < chance < 1:
        raise ValueError(f"chance must lie strictly between 0 and 1, not {chance}")
    lo, hi = 1e-3, 1e5
    while hi / lo > 1.01:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if chance_within(mid, half_width, length) >= chance else (lo, mid)
    return round(lo, 1)
