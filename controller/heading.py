"""A held heading: an outer loop that steers any snake gait towards a commanded world heading
through its kappa (eq. 11's offset; controller.steering), from the estimated heading alone
(docs/controller.md, "The held heading"). It is not part of the paper: its controllers are
torque-only, and a gait run with a held heading also reads the IMU (`senses` says so).

What it steers by is the body's heading psi: the yaw of its modules' mean axis
(controller.estimation.body_heading), not the virtual chassis's yaw. The chassis's x axis is
the body's principal axis; on a peg board the pegs push the body into shapes whose first two
principal axes trade places, and its yaw then turns through 90 to 180 deg in a cycle while
the body does not. Steered by that yaw, the obstacle-aided gait left the training boards by a
side 6 to 9 times in 10; steered by the mean axis, 0 (docs/experiments.md).

The loop, a dynamical system in the error e = wrap(psi_a - psi_bar):

    psi_bar(t) = (1 / P) int_{t-P}^{t} psi dt          the heading over one wave period P
    y'     = v sin(psi - psi*)                          the distance left of the line along
                                                        psi* through where it was set
    psi_a  = psi* - atan(y / Delta)                     line of sight to a point Delta ahead
                                                        (Liljebaeck et al., TCST 2012)
    kappa* = c G sin(e)                                 |e| inside the latch
    kappa* = c s kappa_max                              latched: s = sign(e) when |e| > e_on,
                                                        held until |e| < e_off (e_off < e_on)
    kappa' = clip(kappa* - kappa, +-r)                  the steering's slew limit on kappa,
                                                        |kappa| <= kappa_max

c is the gait's `turning` (ShapeFunction.turning): kappa > 0 turns the lateral waves
clockwise (c = -1, docs/daemon.md, "Steering") and the caterpillar counter-clockwise (c = +1),
so c G sin(e) turns either towards psi*. The mean over the span after which the gait's shape
repeats (one period; the caterpillar's sway, two) takes out the wobble an undulating body's
axis makes at the wave's frequency, which a loop faster than the wave would chase. The latch is the
hysteresis of a bi-stable system (Sartoretti et al., ICRA 2021): a body pointing backwards
commits to one way round instead of dithering where sin(e) changes sign. A gait with an
unjamming turn (controller.unjam) turns, at its next stall, towards psi* when |e| > e_unjam
instead of the other way from its last; both turns add on the same joints.

The line's y is dead reckoning from the heading alone at the gait's nominal speed v: it sees
the drift that comes from pointing askew, and not a body shoved sideways by pegs or rocks,
which no sensor here measures. On the training boards it had the sign of the true drift on 17
of 20 and about half its size (docs/experiments.md). `lookahead = None` holds the heading
alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cpg.controller import CPGController
from .estimation.rotations import wrap
from .observation import CHASSIS, Observation


@dataclass(frozen=True)
class HoldGains:
    """The held heading's constants (module docstring), chosen on the training boards
    pegs:9000-9009 (docs/experiments.md, "The held heading")."""

    gain: float = 0.3  # G, rad of kappa per unit sin(e)
    kappa_max: float = 0.2  # rad
    rate: float = 0.1  # r, rad/s: kappa's slew
    window: float = 1.0  # the mean's span, in wave periods
    latch_on: float = math.radians(150.0)  # e_on
    latch_off: float = math.radians(90.0)  # e_off
    unjam_beyond: float = 0.3  # e_unjam, rad
    lookahead: float | None = 1.0  # Delta, m: steer back to the line (None: the heading alone)
    speed: float = 0.04  # v, m/s: the gait's nominal speed, for the line's cross-track estimate

    def __post_init__(self) -> None:
        if self.lookahead is not None and not (self.lookahead > 0 and self.speed > 0):
            raise ValueError(f"a line to hold needs lookahead > 0 m and speed > 0 m/s: {self}")
        if not (self.gain > 0 and self.kappa_max > 0 and self.rate > 0 and self.window > 0):
            raise ValueError(f"a held heading needs gain, kappa_max, rate and window > 0: {self}")
        if not 0 < self.latch_off < self.latch_on <= math.pi:
            raise ValueError(f"the latch needs 0 < latch_off < latch_on <= pi rad: {self}")


class HeadingHold:
    """The loop of the module docstring: `update(psi, dt)` takes the estimated heading and
    returns kappa* (the slew and the range are the steering's `Limit` on kappa)."""

    def __init__(self, period: float, target: float = 0.0, gains: HoldGains = HoldGains(),
                 turning: float = -1.0):
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"a held heading averages over the wave's period > 0, got {period}")
        if turning not in (-1.0, 1.0):
            raise ValueError(f"turning is -1 (kappa > 0 turns clockwise) or +1, not {turning}")
        self.gains, self.period = gains, float(period)
        self.turning = float(turning)  # the gait's (ShapeFunction.turning)
        self.target = float(target)
        self.reset()

    def reset(self) -> None:
        self._ring: np.ndarray | None = None
        self._k, self._sum = 0, 0.0
        self.heading = math.nan  # psi_bar, rad
        self.error = 0.0  # e, rad
        self.latched = 0.0  # s while latched, else 0
        self.kappa = 0.0  # kappa*
        self.cross = 0.0  # y_hat, m: the estimated distance to the left of the line
        self.aim = self.target  # psi*, less the line-of-sight correction

    def set_target(self, heading: float) -> None:
        """A new heading: with a lookahead, along a new line through where the body is."""
        if not np.isfinite(heading):
            raise ValueError(f"heading = {heading!r}: a finite number of radians")
        self.target = float(heading)
        self.cross = 0.0

    def update(self, heading: float, dt: float) -> float:
        """kappa* after this cycle's estimated heading psi (rad, unwrapped)."""
        n = max(1, int(round(self.gains.window * self.period / dt)))
        if self._ring is None or len(self._ring) != n:
            self._ring = np.full(n, float(heading))
            self._k, self._sum = 0, float(heading) * n
        i = self._k % n
        self._sum += heading - self._ring[i]
        self._ring[i] = heading
        self._k += 1
        if self._k % (8 * n) == 0:  # the running sum's rounding, taken out now and then
            self._sum = float(self._ring.sum())
        g = self.gains
        self.heading = self._sum / n
        self.aim = self.target
        if g.lookahead is not None:  # line of sight to a point `lookahead` ahead on the line
            self.cross += g.speed * math.sin(heading - self.target) * dt
            self.aim = self.target - math.atan(self.cross / g.lookahead)
        e = self.error = wrap(self.aim - self.heading)
        if self.latched and abs(e) < g.latch_off:
            self.latched = 0.0
        elif not self.latched and abs(e) > g.latch_on:
            self.latched = math.copysign(1.0, e)
        raw = self.turning * (self.latched * g.kappa_max if self.latched else
                              g.gain * math.sin(e))
        self.kappa = float(np.clip(raw, -g.kappa_max, g.kappa_max))
        return self.kappa

    def unjam_side(self) -> float | None:
        """The side (+1: towards +kappa) an unjamming turn should take, or None (no say)."""
        e = self.error
        return self.turning * math.copysign(1.0, e) if abs(e) > self.gains.unjam_beyond else None


class OffsetHeld:
    """A controller without a shape (the CPGs of section VI) holding a heading: the loop's
    kappa, slewed at `gains.rate`, added to the set-points of its in-plane joints (`indices`),
    as a shape's kappa is (eq. 11's offset). Everything else is the controller's own."""

    def __init__(self, controller: CPGController, hold: HeadingHold):
        self.inner, self.hold = controller, hold
        self.indices = controller.indices  # its in-plane joints
        self.kappa = 0.0

    def __getattr__(self, name: str):
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    @property
    def senses(self) -> frozenset[str]:
        return self.inner.senses | {CHASSIS}

    @property
    def mode(self) -> dict[str, float]:
        return {**(self.inner.mode or {}), **hold_mode(self.hold, self.kappa)}

    def reset(self, t0: float = 0.0) -> np.ndarray:
        self.hold.reset()
        self.kappa = 0.0
        return self.inner.reset(t0)

    def step(self, obs: Observation, dt: float) -> np.ndarray:
        if obs.chassis is not None:
            target = self.hold.update(obs.chassis.heading, dt)
            step = self.hold.gains.rate * dt
            self.kappa += float(np.clip(target - self.kappa, -step, step))
        theta = self.inner.step(obs, dt)
        if self.kappa:
            theta = theta.copy()
            theta[self.indices] += self.kappa
        return theta


def hold_mode(hold: HeadingHold, kappa: float) -> dict[str, float]:
    """The held heading's state for a run's /mode: the commanded and the averaged estimated
    heading (rad), the error, and the kappa it steers with now."""
    return {"heading_target": hold.target, "heading_mean": hold.heading,
            "heading_error": hold.error, "heading_aim": hold.aim, "cross_track": hold.cross,
            "kappa_held": kappa}
