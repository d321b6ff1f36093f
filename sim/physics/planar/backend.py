"""`PlanarBackend`: the simulated modules' physics for the 18-module snake in the plane."""

from __future__ import annotations

import json

import numpy as np

from ..backend import PhysicsBackend, SplitStep
from ...world.ground_truth import GroundTruth
from ...module.signals import GRAVITY, Inertial, Sensors
from ...world.solids import Scenery, Solid, yaw_lying_quaternions
from ...module.motor import SeaMotors
from ...world.robots import SNAKE18, RobotSpec
from ...world.pegs import PegArray
from .render import Frame
from .substeps import CompiledPeriod, compiled_available, numpy_period
from .world import PlanarWorld, StepMeasurement


PEG_HEIGHT = 0.1  # m: how tall a viewer draws the pegs (the plane has no height)


class PlanarBackend(SplitStep, PhysicsBackend, GroundTruth):
    """18 SEA modules: the 9 in-plane ones (modules 1, 3, ..., joint indices 0, 2, ...) drive
    the yaw joints of `PlanarWorld`; the 9 out-of-plane ones face a rigid output held at 0 in
    the plane, so they answer on the bus and report the torque of their own spring. The motor
    side is the same `SeaMotors` as every backend's.

    `initial_joints` (one angle per in-plane joint) lays the snake down already bent, its
    springs at rest: as a robot placed in its shape, not bent into it against the ground.

    `step(dt)` runs round(dt / physics_dt) substeps of physics (lockstep gives one control
    period per SYNC), then records the ground truth of that period in `last` and the centre of
    mass in `path`. The substeps run compiled where they can (`substeps.py`; `compiled=False`
    always takes the numpy loop), with the same results.
    """

    def __init__(self, pegs: PegArray, spec: RobotSpec = SNAKE18, *, physics_dt: float = 0.001,
                 servo_rate: float = 200.0, spring_k: float | None = None,
                 record_every: int = 0, initial_joints=None, compiled: bool = True, **world):
        self.spec = spec
        self.n = spec.n_modules
        k = spec.spring_k if spring_k is None else spring_k
        self.world = PlanarWorld(pegs, spec, spring_k=k, **world)
        self.motors = SeaMotors(self.n, spring_k=k, servo_rate=servo_rate)
        self.physics_dt = physics_dt
        self._compiled = CompiledPeriod(self.world) if compiled and compiled_available() else None
        self._pending = None  # (theta, dt) of a step begun and not finished
        self.time = 0.0
        self.in_plane = np.arange(0, self.n, 2)
        self._theta = np.zeros(self.n)
        self._omega = np.zeros(self.n)
        if initial_joints is not None:  # laid down bent (in-plane joints), motors at rest there
            self.world.pose(initial_joints)
            self._theta[self.in_plane] = self.world.joint_angles()
            self.motors.theta_m = self._theta.copy()
            self.motors.target = self._theta.copy()
        self.path = [self.world.centre_of_mass()]
        self.times = [0.0]
        self._taken = self.world.take_measure()  # `last`'s makings
        self._last: StepMeasurement | None = None
        self.record_every = int(record_every)  # keep a picture frame every N steps (0: none)
        self.frames: list[Frame] = [self.frame()] if self.record_every else []
        self._steps = 0
        self._imu_before: tuple | None = None  # (time, module yaws, module velocities)

    def command(self, mode, target, velocity_ff, speed_limit, torque_limit) -> None:
        self.motors.command(mode, target, velocity_ff, speed_limit, torque_limit)

    def _begin(self, dt: float, wait: bool) -> None:
        """The period's substeps (SplitStep), compiled ones in the worker's thread unless
        `wait`."""
        self.finish_step()
        steps = max(1, int(round(dt / self.physics_dt)))
        h = dt / steps
        theta = self._theta.copy()
        self.motors.begin()
        if self._compiled is not None and self._compiled.takes(dt):
            self._compiled.start(self.motors, theta, steps, h, wait)
        else:
            numpy_period(self.world, self.motors, theta, self.in_plane, steps, h)
        self._pending = (theta, dt)
        self.time += dt

    def finish_step(self) -> None:
        if self._pending is None:
            return
        theta, dt = self._pending
        self._pending = None
        world, motors = self.world, self.motors
        if self._compiled is not None and self._compiled.running:
            self._compiled.finish(motors)
        self._theta = theta
        self._omega = np.zeros(self.n)
        self._omega[self.in_plane] = world.joint_rates()
        motors.end(theta, dt)
        self._taken, self._last = world.take_measure(), None
        self.path.append(world.centre_of_mass())
        self.times.append(self.time)
        self._steps += 1
        if self.record_every and self._steps % self.record_every == 0:
            self.frames.append(self.frame())

    @property
    def last(self) -> StepMeasurement:
        """Ground truth over the last period (`PlanarWorld.measure`), computed when first read:
        a run reads it seldom, and its arithmetic was a twentieth of a control cycle."""
        if self._last is None:
            self._last = self.world.measurement(self._taken)
        return self._last

    def frame(self) -> Frame:
        """The snake now, for pictures."""
        return Frame(self.time, self.world.module_positions(), self.world.centre_of_mass())

    def sense(self) -> Sensors:
        return self.motors.sensors(self._theta, self._omega)

    def inertial(self) -> Inertial:
        """Each module's IMU, at its centre on its link, averaged over the time since the last
        reading, as an IMU's digital filter averages its internal samples down to its output
        rate: the link's mean yaw rate about z (its turn over that time); the in-plane specific
        force, the centre's mean acceleration (its change of velocity over that time), in the
        module's frame (x along the link towards the head, y to its left); gravity on z. The
        first reading, with nothing before it, is the rate now and no acceleration."""
        links = self.world.link_motion()
        link = self._link_of_module
        angle, rate = links[link, 0], links[link, 5]
        c, s = np.cos(angle), np.sin(angle)
        along = self._module_offsets  # the module's centre from its link's, along the link
        velocity = links[link, 3:5] + (rate * along)[:, None] * np.stack([-s, c], axis=1)
        acceleration = np.zeros_like(velocity)
        before = self._imu_before
        if before is not None and self.time > before[0]:
            span = self.time - before[0]
            acceleration = (velocity - before[2]) / span
            rate = (angle - before[1]) / span
        self._imu_before = (self.time, angle, velocity)
        force = np.stack([c * acceleration[:, 0] + s * acceleration[:, 1],
                          -s * acceleration[:, 0] + c * acceleration[:, 1],
                          np.full(self.n, GRAVITY)], axis=1)
        gyro = np.zeros((self.n, 3))
        gyro[:, 2] = rate
        return Inertial(gyro, force)

    @property
    def _module_offsets(self) -> np.ndarray:
        """Each module's centre from its link's centre, along the link, m."""
        L = self.spec.module_length
        return np.array([o for g in self.world.link_modules
                         for o in ([0.0] if len(g) == 1 else [L / 2, -L / 2])])

    # ------------------------------------------------------------------ ground truth
    def spring_torque(self) -> np.ndarray:
        """k (motor - output) per module, from the physics' own state."""
        return self.motors.torque(self._theta)

    def external_torque(self) -> np.ndarray:
        """The pegs' and pushes' torque about each module's joint over the last step (0 on the
        out-of-plane modules, which no planar force can turn)."""
        out = np.zeros(self.n)
        out[self.in_plane] = self.last.external_torque
        return out

    @property
    def pegs(self) -> PegArray:
        return self.world.pegs

    def module_positions(self) -> np.ndarray:
        return self.world.module_positions()

    def module_rotations(self) -> np.ndarray:
        """Each module turned about z by its link's angle."""
        yaw = self.world.link_angles()[self._link_of_module]
        c, s = np.cos(yaw), np.sin(yaw)
        out = np.zeros((self.n, 3, 3))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
        return out

    def centre_of_mass(self) -> np.ndarray:
        return self.world.centre_of_mass()

    def metadata(self) -> dict[str, str]:
        """The pegs, so `sea log render` can draw the board again."""
        pegs = self.world.pegs
        return {"radius": str(pegs.radius), "pegs": json.dumps(pegs.centres.round(5).tolist())}

    def scenery(self) -> Scenery:
        """The pegs (cylinders PEG_HEIGHT tall, standing on the floor) and the modules
        (cylinders of their diameter and length, lying along their link)."""
        pegs, spec = self.world.pegs, self.spec
        d = 2 * pegs.radius
        fixed = [Solid(f"peg{i}", "cylinder", (d, d, PEG_HEIGHT), -1, False,
                       (float(x), float(y), PEG_HEIGHT / 2, 1.0, 0.0, 0.0, 0.0))
                 for i, (x, y) in enumerate(pegs.centres.round(5).tolist())]
        moving = [Solid(f"module{i + 1}", "cylinder",
                        (spec.module_diameter, spec.module_diameter, spec.module_length), i)
                  for i in range(self.n)]
        return Scenery(fixed, moving, planar=True, modules=self.n)

    def solid_poses(self) -> np.ndarray:
        """(18, 7) poses of the modules (Scenery.moving), lying on the floor."""
        world = self.world
        yaw = world.link_angles()[self._link_of_module]
        xy = world.module_positions()
        z = np.full((len(xy), 1), self.spec.module_diameter / 2)
        return np.hstack([xy, z, yaw_lying_quaternions(yaw)])

    @property
    def _link_of_module(self) -> np.ndarray:
        return np.array([i for i, g in enumerate(self.world.link_modules) for _ in g])

    def add_push(self, push) -> None:
        self.world.add_push(push)
