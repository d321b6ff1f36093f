"""Shape as the middle layer (the paper's conclusion): a running gait's nominal parameters,
changed by a planner while the compliant controller runs.

`SteeredShape` wraps a shape function; the compliant dynamics around it (eqs. 9 and 10) are
untouched, so sigma_d and its rate carry over every change. What can change:

- `kappa` (rad): a constant curvature added to every joint the shape drives in the floor's
  plane (the offset of eq. 11; on a 3-D shape its in-plane joints only), which turns the
  snake's heading;
- `omega` (rad/s): the wave's speed. The shape is evaluated on a gait clock tau with
  d tau / dt = omega / omega_0, so the wave and its travelling windows (eqs. 15, 16) speed up,
  slow down or, with omega < 0, run tail to head;
- `amplitude` (rad): A0, the nominal amplitude: every amplitude parameter (A, A1, ...) of
  sigma_0 scaled by A0 over the shape's own;
- `eta`: the spatial frequency, on shapes without travelling windows (a window train's
  centres follow omega / eta, so a running change would move them all);
- `height`, `roll`: the hexapod's H and R set-points (eq. 19's stance);
- `heading` (rad), with a held heading (controller.heading; `held`): its target, kappa then
  being the hold's.

Each parameter moves towards its target at most `rate` per second, within [low, high]
(`Limit`, from the controller's TOML `[steering]` table; where it says nothing,
`DEFAULT_LIMITS`, with omega's range widened to the gait's own omega if that lies outside), so
the joint set-points stay continuous. A command is checked whole against the limits before any of it is taken (`check`):
a value out of range or a parameter this gait does not have refuses all of it, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .heading import HeadingHold, HoldGains, OffsetHeld, hold_mode
from .observation import CHASSIS, Observation
from .shapes.base import Embedded, ShapeFunction


@dataclass(frozen=True)
class Limit:
    """A steerable parameter's range and slew rate (units per second)."""

    low: float
    high: float
    rate: float

    def __post_init__(self) -> None:
        if not (np.isfinite([self.low, self.high, self.rate]).all() and self.low <= self.high
                and self.rate > 0):
            raise ValueError(f"a steering limit needs low <= high and rate > 0, finite: {self}")


# defaults where the TOML says nothing: ranges a snake of the paper's kind and its hexapod can
# take, slewed slowly enough that a change alone moves a joint by well under a degree a cycle
DEFAULT_LIMITS = {
    "kappa": Limit(-0.4, 0.4, 0.2),
    "omega": Limit(-3.0, 3.0, 1.0),
    "amplitude": Limit(0.0, 1.5, 0.5),
    "eta": Limit(0.5, 3.0, 0.5),
    "height": Limit(0.0, 1.0, 0.2),
    "roll": Limit(-0.5, 0.5, 0.2),
}


def _core(shape: ShapeFunction) -> ShapeFunction:
    return shape.inner if isinstance(shape, Embedded) else shape


class SteeredShape(ShapeFunction):
    """`inner` with its nominal parameters steerable at run time (see the module)."""

    def __init__(self, inner: ShapeFunction, limits: dict[str, Limit] | None = None):
        self.inner = inner
        self.n_joints = inner.n_joints
        self.names = inner.names
        core = _core(inner)
        # kappa turns the heading: the joints that bend in the floor's plane (a 3-D shape's
        # in-plane mask; a planar shape embedded on the snake, its own joints)
        self._driven = (inner.indices if isinstance(inner, Embedded)
                        else np.flatnonzero(core.in_plane) if core.in_plane is not None
                        else np.arange(inner.n_joints))
        sigma0 = np.asarray(inner.nominal(0.0)[0], dtype=float)
        self._amp_mask = np.array([n.startswith("A") for n in self.names])
        self.amplitude0 = float(np.max(np.abs(sigma0[self._amp_mask]))) if self._amp_mask.any() \
            else 0.0
        self.omega0 = float(core.omega)
        self.values: dict[str, float] = {}  # each steerable parameter's value now
        if self._amp_mask.any():
            self.values["amplitude"] = self.amplitude0
        if self.omega0 != 0.0:
            self.values["omega"] = self.omega0
        if self.names == ("H", "R"):
            self.values["height"], self.values["roll"] = (float(x) for x in sigma0)
        else:
            self.values["kappa"] = 0.0
        if core.eta is not None and core.windows is None:
            self.values["eta"] = float(core.eta)
        defaults = dict(DEFAULT_LIMITS)
        if abs(self.omega0) > defaults["omega"].high:  # a gait faster than the default range
            w = defaults["omega"]
            defaults["omega"] = Limit(-abs(self.omega0), abs(self.omega0), w.rate)
        self.limits = {k: (limits or {}).get(k, defaults[k]) for k in self.values}
        self.targets = dict(self.values)
        self._tau, self._t = 0.0, 0.0  # the gait clock, and the time it was read at
        win = core.windows
        self._win_nominal0 = None if win is None else win.nominal_values.copy()

    # ------------------------------------------------------------------ commands
    def check(self, command: dict) -> dict[str, float]:
        """The command as {parameter: target}, or a ValueError naming what refuses it whole."""
        if not isinstance(command, dict) or not command:
            raise ValueError("a command sets one or more parameters: {name: value, ...}")
        out = {}
        for name, value in command.items():
            if name not in self.values:
                raise ValueError(f"this gait has no steerable {name!r}; it has "
                                 f"{', '.join(sorted(self.values))}")
            try:
                x = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: {value!r} is not a number") from None
            lim = self.limits[name]
            if not (np.isfinite(x) and lim.low <= x <= lim.high):
                raise ValueError(f"{name} = {value!r} is outside [{lim.low:g}, {lim.high:g}]")
            out[name] = x
        return out

    def command(self, command: dict) -> dict[str, float]:
        """Set targets (all of the command, or none of it: `check`); returns them."""
        targets = self.check(command)
        self.targets.update(targets)
        return targets

    def advance(self, t: float, dt: float) -> None:
        """Slew every parameter towards its target over dt, and fix the gait clock at t (the
        controller's time now): from here tau runs at the new omega."""
        self._tau = self.tau(t)
        self._t = float(t)
        for name, target in self.targets.items():
            now, step = self.values[name], self.limits[name].rate * dt
            self.values[name] = now + float(np.clip(target - now, -step, step))
        core = _core(self.inner)
        self._window_nominal(core)
        if "eta" in self.values and core.eta != self.values["eta"]:
            core.eta = self.values["eta"]
            if core.basis is not None:  # the linear serpenoid's fixed basis (eq. 12)
                s = np.arange(core.n_joints) * 2 * np.pi / core.n_joints
                core.basis = np.column_stack([np.ones(core.n_joints), np.sin(core.eta * s),
                                              np.cos(core.eta * s)])

    def _window_nominal(self, core) -> None:
        """A window train's windows that enter the body (its lattice's ghosts, eq. 16) carry
        the nominal amplitude: the steered one, or a wrap would bring in the old."""
        win = core.windows
        if win is None or "amplitude" not in self.values:
            return
        new = self._win_nominal0.copy()
        new[0] *= self._scale()[self._amp_mask][0]  # row 0: the amplitudes (A, then phi)
        old = win.nominal_values
        if np.array_equal(new, old):
            return
        ghosts = np.ones(win.n_lattice, dtype=bool)
        ghosts[win.slots] = False
        for row in range(len(new)):  # the fills still at the old nominal take the new
            fill = ghosts & (win.lattice[row] == old[row])
            win.lattice[row, fill] = new[row]
        win.nominal_values = new

    @property
    def speed(self) -> float:
        """d tau / dt: omega over the shape's own (1 for a gait that cannot change it)."""
        return self.values["omega"] / self.omega0 if "omega" in self.values else 1.0

    def tau(self, t: float) -> float:
        return self._tau + (float(t) - self._t) * self.speed

    # ------------------------------------------------------------------ the shape
    def _scale(self) -> np.ndarray:
        scale = np.ones(len(self.names))
        if "amplitude" in self.values and self.amplitude0 > 0:
            scale[self._amp_mask] = self.values["amplitude"] / self.amplitude0
        return scale

    def nominal(self, t):
        sigma, rate, accel = self.inner.nominal(self.tau(t))
        k, v = self._scale(), self.speed
        sigma, rate, accel = sigma * k, rate * k * v, accel * k * v * v
        if "height" in self.values:
            sigma = np.array([self.values["height"], self.values["roll"]])
        return sigma, rate, accel

    def _offset(self, theta: np.ndarray) -> np.ndarray:
        kappa = self.values.get("kappa", 0.0)
        if kappa:
            theta = theta.copy()
            theta[self._driven] += kappa
        return theta

    def theta(self, sigma, t):
        return self._offset(self.inner.theta(sigma, self.tau(t)))

    def jacobian(self, sigma, t):
        return self.inner.jacobian(sigma, self.tau(t))

    def evaluate(self, sigma, t):
        theta, jac = self.inner.evaluate(sigma, self.tau(t))
        return self._offset(theta), jac

    # jacobian_rate: the base class's central differences in t go through tau(t), which
    # gives d J / dt = speed * d J / d tau + sum_k d J / d sigma_k sigma_rate_k

    def recirculate(self, t, sigma):
        return self.inner.recirculate(self.tau(t), sigma)

    def shift(self, values, n, fill=0.0):
        return self.inner.shift(values, n, fill)

    def reset(self):
        self.inner.reset()
        self._tau, self._t = 0.0, 0.0
        self._window_nominal(_core(self.inner))


def limits_from_table(table: dict | None) -> dict[str, Limit]:
    """`[steering]` of a controller's TOML: `name = {low = .., high = .., rate = ..}`."""
    out = {}
    for name, spec in (table or {}).items():
        if name not in DEFAULT_LIMITS:
            raise ValueError(f"[steering] {name}: not a steerable parameter; they are "
                             f"{', '.join(DEFAULT_LIMITS)}")
        if not isinstance(spec, dict) or set(spec) - {"low", "high", "rate"}:
            raise ValueError(f"[steering] {name}: a table of low, high and rate")
        base = DEFAULT_LIMITS[name]
        out[name] = Limit(float(spec.get("low", base.low)), float(spec.get("high", base.high)),
                          float(spec.get("rate", base.rate)))
    return out


@dataclass(frozen=True)
class Adapt:
    """A nominal shape that adapts (the paper's future work, "learning and adapting the
    nominal shape"): A0, sigma_0's amplitude, follows the running mean of sigma_d's amplitude
    parameters, an exponential average with time constant `tau` s, kept within [low, high]."""

    tau: float = 30.0
    low: float = 0.5
    high: float = 1.5

    def __post_init__(self) -> None:
        if not (self.tau > 0 and np.isfinite([self.low, self.high]).all()
                and 0 <= self.low <= self.high):
            raise ValueError(f"adapt needs tau > 0 and 0 <= low <= high: {self}")


class SteeredController:
    """A `ShapeController` whose shape is a `SteeredShape`: the same controller (its name,
    robot, shape state, compliance), with `command` taking a planner's targets and each `step`
    slewing towards them first; with `adapt`, its nominal amplitude follows sigma_d; with
    `hold` (controller.heading), a held heading sets kappa's target every step from the
    observation's estimate, and `command` takes its `heading`."""

    def __init__(self, controller, limits: dict[str, Limit] | None = None,
                 adapt: Adapt | None = None, hold: HeadingHold | None = None):
        from .obstacle import ObstacleAided
        from .shape_controller import ShapeController
        if not isinstance(controller, ShapeController):
            raise ValueError(f"{getattr(controller, 'name', controller)!r} is not a shape "
                             "controller: only shape-based gaits take steering commands")
        if not isinstance(controller.shape, SteeredShape):
            controller.shape = SteeredShape(controller.shape, limits)
        self.inner = controller
        self.steering: SteeredShape = controller.shape
        if adapt is not None and "amplitude" not in self.steering.values:
            raise ValueError(f"{controller.name}: no amplitude parameters to adapt")
        self.adapt = adapt
        if hold is not None and "kappa" not in self.steering.values:
            raise ValueError(f"{controller.name}: no kappa to hold a heading with (a snake "
                             "gait's offset, eq. 11)")
        self.hold = hold
        if hold is not None:  # the held heading's range and slew on kappa
            g = hold.gains
            self.steering.limits["kappa"] = Limit(-g.kappa_max, g.kappa_max, g.rate)
        self._unjam = controller.unjam if isinstance(controller, ObstacleAided) else None
        self.estimated_heading: float | None = None  # the last observation's chassis.heading
        self.inner.reset()
        self._mean = self.steering.amplitude0  # the running mean of sigma_d's amplitude

    def __getattr__(self, name: str):
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    @property
    def mode(self) -> dict[str, float] | None:
        """The gait's mode, and a held heading's state (controller.heading.hold_mode)."""
        if self.hold is None:
            return self.inner.mode
        return {**(self.inner.mode or {}), **hold_mode(self.hold, self.steering.values["kappa"])}

    @property
    def senses(self) -> frozenset[str]:
        """The gait's senses, and with a held heading the estimate of where the body points."""
        return self.inner.senses | {CHASSIS} if self.hold is not None else self.inner.senses

    def check(self, command: dict) -> dict[str, float]:
        """The command as {parameter: target}, or a ValueError naming what refuses it whole:
        the steering's parameters (`SteeredShape.check`), and `heading` (rad, from the
        heading the robot started in) for a held heading, which then owns kappa."""
        if not isinstance(command, dict) or not command:
            raise ValueError("a command sets one or more parameters: {name: value, ...}")
        rest = {k: v for k, v in command.items() if k != "heading"}
        out = self.steering.check(rest) if rest else {}
        if self.hold is not None and "kappa" in out:
            raise ValueError("kappa is the held heading's: steer by heading=RAD instead")
        if "heading" in command:
            if self.hold is None:
                raise ValueError(f"{self.inner.name} holds no heading: run it with one "
                                 "(sea control --heading DEG) to steer by heading")
            try:
                heading = float(command["heading"])
            except (TypeError, ValueError):
                raise ValueError(f"heading: {command['heading']!r} is not a number") from None
            if not np.isfinite(heading):
                raise ValueError(f"heading = {heading!r}: a finite number of radians")
            out["heading"] = heading
        return out

    def command(self, command: dict) -> dict[str, float]:
        """Set targets (all of the command, or none of it: `check`); returns them."""
        targets = self.check(command)
        rest = {k: v for k, v in targets.items() if k != "heading"}
        if rest:
            self.steering.targets.update(rest)
        if "heading" in targets:
            self.hold.set_target(targets["heading"])
        return targets

    def reset(self, t0: float = 0.0) -> np.ndarray:
        self._mean = self.steering.amplitude0
        if self.hold is not None:
            self.hold.reset()
        return self.inner.reset(t0)

    def step(self, obs: Observation, dt: float) -> np.ndarray:
        if obs.chassis is not None:  # for a planner: where the body points, by the estimate
            self.estimated_heading = obs.chassis.heading
            if self.hold is not None:
                self.steering.targets["kappa"] = self.hold.update(obs.chassis.heading, dt)
                if self._unjam is not None:
                    self._unjam.prefer = self.hold.unjam_side()
        self.steering.advance(self.inner.t, dt)
        theta = self.inner.step(obs, dt)
        if self.adapt is not None:
            s, a = self.steering, self.adapt
            amps = np.abs(self.inner.sigma_d[s._amp_mask])
            self._mean += (dt / a.tau) * (float(amps.mean()) - self._mean)
            s.values["amplitude"] = s.targets["amplitude"] = float(
                np.clip(self._mean, a.low, a.high))
        return theta


def held(controller, heading: float = 0.0, limits: dict[str, Limit] | None = None,
         gains: HoldGains = HoldGains()):
    """`controller` holding `heading` (rad from the heading the robot started in; controller.
    heading): a shape gait as a `SteeredController` (its kappa owned by the hold, its other
    parameters still steerable), a CPG through its in-plane joints' offset (`OffsetHeld`)."""
    from .cpg.controller import CPGController
    from .shape_controller import ShapeController
    omega = float(controller.omega or 0.0)
    if omega == 0.0:
        raise ValueError(f"{controller.name}: a held heading averages over the wave's period, "
                         "and this gait has no wave (omega = 0)")
    if isinstance(controller, ShapeController):
        core = _core(controller.shape.inner if isinstance(controller.shape, SteeredShape)
                     else controller.shape)
        hold = HeadingHold(core.repeats * 2 * np.pi / abs(omega), heading, gains, core.turning)
        return SteeredController(controller, limits, hold=hold)
    if isinstance(controller, CPGController):
        return OffsetHeld(controller, HeadingHold(2 * np.pi / abs(omega), heading, gains))
    raise ValueError(f"{controller.name}: neither a shape gait nor a CPG, so no kappa to hold "
                     "a heading with")
