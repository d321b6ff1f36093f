"""Getting unstuck from proprioception alone: a stall seen in the joint torques' periodicity,
and a bounded turn of the wave that it drives (docs/controller.md, "obstacle-aided").

**Why periodicity.** A snake that moves through pegs meets new pegs, so the torques its joints
feel change from one wave period to the next. A snake that stays where it is, whether it is
wedged against a peg or undulating on bare floor out of their reach, goes through the same
contacts every period: its joint torques repeat with the wave's period P. So

    r(t) = tau(t) - tau(t - P),
    R' = (|r|^2 - R) / T_m,     S' = (|tau(t)|^2 + |tau(t - P)|^2 - S) / T_m,
    q = R / S

is near 0 for a stalled body and near 1 for torques that do not repeat (two unrelated signals of
equal power give q = 1). It needs no pose, no pegs and no model of the floor: only the torques
the modules report, the wave's period and time. T_m (the memory) is a number of periods.

**The unjamming mode** is a two-state system with hysteresis on q, and a turn that it drives:

    z: 0 -> 1 when q < q_stuck,   1 -> 0 when q > q_moving    (q_stuck < q_moving)
    kappa_u' = z s r_turn - (1 - z) kappa_u / T_back,    |kappa_u| <= kappa_max

While stuck (z = 1) the wave's offset kappa_u (the kappa of eq. 11) ramps at r_turn towards
s kappa_max, which steers the head into a new line among the pegs; the sign s alternates from
one stall to the next, so that two stalls in a row turn the body both ways, unless a held
heading (controller.heading) prefers a side (`prefer`). Once the torques
stop repeating (z = 0) the turn relaxes to 0 with time constant T_back. Nothing is timed: how
long a turn lasts is how long the body takes to feel something new.
"""

from __future__ import annotations

import math

import numpy as np


class Periodicity:
    """q(t) of the module text: how far the torques are from repeating with period P."""

    def __init__(self, n_joints: int, period: float, memory: float = 1.0):
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"the stall detector needs the wave's period > 0, got {period}")
        if not (np.isfinite(memory) and memory > 0):
            raise ValueError(f"memory (periods) must be > 0, got {memory}")
        self.n, self.period, self.memory = int(n_joints), float(period), float(memory)
        self.reset()

    def reset(self) -> None:
        self._buf: np.ndarray | None = None  # one period of torques, at the first step's dt
        self._dt = 0.0
        self._k = 0
        self._residual, self._power = 0.0, 0.0
        self.q = 1.0  # "moving" until one memory of evidence says otherwise
        self.elapsed = 0.0  # time since the buffer filled

    @property
    def ready(self) -> bool:
        """One period recorded and one memory of comparisons since."""
        return self.elapsed >= self.memory * self.period

    def update(self, tau: np.ndarray, dt: float) -> float:
        if self._buf is None or dt != self._dt:  # a new step length: start again
            self._dt = float(dt)
            self._buf = np.zeros((max(1, int(round(self.period / dt))), self.n))
            self._k, self._residual, self._power, self.q, self.elapsed = 0, 0.0, 0.0, 1.0, 0.0
        i = self._k % len(self._buf)
        old = self._buf[i].copy()
        self._buf[i] = tau
        self._k += 1
        if self._k <= len(self._buf):
            return self.q
        a = min(1.0, dt / (self.memory * self.period))
        diff = tau - old
        self._residual += a * (float(diff @ diff) - self._residual)
        self._power += a * (float(tau @ tau + old @ old) - self._power)
        self.elapsed += dt
        self.q = self._residual / self._power if self._power > 0 else 0.0
        return self.q


class Unjam:
    """The unjamming mode of the module text: z, the stall state, and kappa_u, the turn."""

    def __init__(self, n_joints: int, period: float, *, memory: float = 1.0,
                 stuck_below: float = 0.1, moving_above: float = 0.3, turn: float = 0.4,
                 turn_rate: float = 0.2, relax: float = 3.0):
        if not 0 <= stuck_below < moving_above:
            raise ValueError(f"the thresholds need 0 <= stuck_below < moving_above, got "
                             f"{stuck_below} and {moving_above}")
        if not (turn >= 0 and turn_rate > 0 and relax > 0):
            raise ValueError(f"turn >= 0, turn_rate > 0 and relax > 0, got {turn}, "
                             f"{turn_rate} and {relax}")
        self.detector = Periodicity(n_joints, period, memory)
        self.stuck_below, self.moving_above = float(stuck_below), float(moving_above)
        self.turn, self.turn_rate, self.relax = float(turn), float(turn_rate), float(relax)
        self.reset()

    def reset(self) -> None:
        self.detector.reset()
        self.stuck = False
        self.kappa = 0.0
        self._side = -1.0  # the first stall turns towards +kappa
        self.prefer: float | None = None  # a side for the next stall (+1, -1), or alternate
        self.stalls = 0  # how many times z went 0 -> 1

    @property
    def q(self) -> float:
        return self.detector.q

    def update(self, tau_ext: np.ndarray, dt: float) -> float:
        """Take this step's external torques; returns kappa_u for the next setpoints."""
        q = self.detector.update(tau_ext, dt)
        if not self.stuck and self.detector.ready and q < self.stuck_below:
            self.stuck = True
            self._side = -self._side if self.prefer is None else math.copysign(1.0, self.prefer)
            self.stalls += 1
        elif self.stuck and q > self.moving_above:
            self.stuck = False
        if self.stuck:
            target = self._side * self.turn
            self.kappa += float(np.clip(target - self.kappa, -self.turn_rate * dt,
                                        self.turn_rate * dt))
        else:
            self.kappa -= self.kappa * min(1.0, dt / self.relax)
        return self.kappa
