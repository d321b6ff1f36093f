"""The substeps of one control period of the planar snake: each 1 ms substep runs the motor
servo (`SeaMotors.drive`), sets the springs' rest angles to the motors' angles, steps Chipmunk,
reads the links' angles, back-drives the motors (`SeaMotors.backdrive`) and collects the pegs'
impulses.

Two implementations give the same results, bit for bit (tests/test_planar_substeps.py):
- `numpy_period`, the reference: the motor model in numpy, Chipmunk through pymunk;
- `CompiledPeriod`, the same loop in C (`_substeps.c`, built by setup.py when a compiler is
  there), one call per period. It calls pymunk's own Chipmunk through the addresses of its
  functions and lets go of the GIL once a period instead of at every Chipmunk call. It takes
  a period with no push acting and no viscous drag, the experiments' case; the rest goes the
  numpy way.

The Python around Chipmunk cost about 30 us a substep against the step's 7 to 10 us
(BENCHMARKS.md, issue 15); this is what the compiled loop removes.
"""

from __future__ import annotations

import numpy as np
from pymunk._chipmunk import ffi, lib

from ... import compiled

try:
    from . import _substeps
except ImportError:  # built without a C compiler: the numpy loop does it all
    _substeps = None

_FUNCTIONS = ("cpSpaceStep", "cpDampedRotarySpringSetRestAngle", "cpBodyGetAngle",
              "cpSpaceEachCachedArbiter", "cpArbiterGetBodies", "cpArbiterTotalImpulse",
              "cpArbiterGetCount", "cpArbiterGetPointA", "cpArbiterGetPointB",
              "cpBodyGetPosition", "cpBodyLocalToWorld", "cpBodyGetAngularVelocity")


def compiled_available() -> bool:
    """Whether the compiled loop is built and not switched off (sim.compiled)."""
    return _substeps is not None and compiled.wanted()


def _address(cdata) -> int:
    return int(ffi.cast("uintptr_t", cdata))


if _substeps is not None:
    _substeps.bind(*(_address(ffi.addressof(lib, name)) for name in _FUNCTIONS))


def numpy_period(world, motors, theta: np.ndarray, in_plane: np.ndarray, steps: int,
                 h: float) -> None:
    """`steps` substeps of h seconds; theta (every module's output angle) is updated in place."""
    for _ in range(steps):
        world.set_motor_angles(motors.drive(theta, h)[in_plane])
        world.step(h)
        angle, _ = world.state()
        theta[in_plane] = angle[1:] - angle[:-1]
        motors.backdrive(theta)


class CompiledPeriod:
    """The compiled loop for one world; `run` returns False (and does nothing) for a period it
    does not take, which the caller then runs with `numpy_period`."""

    def __init__(self, world):
        self.world = world
        self._space = _address(world._cp_space)
        self._springs = np.array([_address(s) for s in world._springs], dtype=np.uintp)
        self._links = np.array([_address(b._body) for b in world.bodies], dtype=np.uintp)
        self._worker = None  # _substeps.Worker, made at the first period started in it
        self._running = None  # (motor angles, rest angles, links' state, steps, h) of a period
        #   not finished
        self._result = None

    def takes(self, dt: float) -> bool:
        """A period with no push acting, no drag, and the world's first (checked) step done."""
        w = self.world
        return (w._checked and not w.drag
                and not any(p.start <= w.time + dt and p.end > w.time for p in w.pushes))

    def run(self, motors, theta: np.ndarray, steps: int, h: float) -> None:
        """The period, in the caller's thread."""
        self.start(motors, theta, steps, h, wait=True)
        self.finish(motors)

    def start(self, motors, theta: np.ndarray, steps: int, h: float, wait: bool = False
              ) -> None:
        """The period, in the worker's thread (in the caller's with `wait`): until `finish`,
        nothing may touch the world, `theta` or the motors' arrays."""
        w, contacts = self.world, self.world._contacts
        contacts._sum()  # substeps stepped the numpy way before this one, in their order
        m = motors.theta_m.copy()  # others may hold the old array, as after a numpy substep
        rest = np.empty(w.n_joints)
        state = np.empty(2 * w.n_links)
        args = (self._space, self._springs, self._links, steps, h, motors.servo_rate,
                motors._any_limp, bool(len(w.pegs)), theta, m, motors._sat, contacts._acc, rest,
                state, motors.target, motors.velocity_ff, motors.speed_limit, motors._reach,
                motors._limp)
        if wait:
            self._result = _substeps.period(*args)
        else:
            if self._worker is None:
                self._worker = _substeps.Worker()
            self._worker.start(*args)
            self._result = None
        self._running = (m, rest, state, steps, h)

    @property
    def running(self) -> bool:
        """A period was started and not finished."""
        return self._running is not None

    def finish(self, motors) -> None:
        """Wait for the started period, then hand its results to the world and the motors."""
        m, rest, state, steps, h = self._running
        self._running = None
        count = self._worker.wait() if self._result is None else self._result
        w = self.world
        w._contacts._count += count
        motors.theta_m = m
        w.rest = rest
        w.moved(state[0::2], state[1::2])
        for _ in range(steps):  # the world's clocks, added up as its own step does
            w.time += h
            w._elapsed += h


class BodyPoints:
    """The world positions of fixed points on bodies, (n, 2): point i is (local_x[i], 0) in
    body i's frame (bodies may repeat), or with local_x None the bodies' positions. One compiled
    call where built, else pymunk's `local_to_world` and `position`; the same numbers."""

    def __init__(self, bodies, local_x=None):
        self.bodies = list(bodies)
        self.local_x = None if local_x is None else [float(x) for x in local_x]
        self._compiled = compiled_available()
        if self._compiled:
            self._ptrs = np.array([_address(b._body) for b in self.bodies], dtype=np.uintp)
            self._x = None if local_x is None else np.array(self.local_x)

    def __call__(self) -> np.ndarray:
        if self._compiled:
            out = np.empty((len(self.bodies), 2))
            _substeps.points(self._ptrs, self._x, out)
            return out
        if self.local_x is None:
            return np.array([tuple(b.position) for b in self.bodies])
        return np.array([tuple(b.local_to_world((x, 0.0)))
                         for b, x in zip(self.bodies, self.local_x)])
