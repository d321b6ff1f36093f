"""`MujocoBackend`: the simulated modules' physics in 3-D (MuJoCo).

The motor side is the same `SeaMotors` as every backend's; the output side is a MuJoCo hinge.
Each physics substep: the motors servo against the joint angles, the spring torque
k (theta_m - theta) goes to the joint's `motor` actuator, MuJoCo steps (joint damping is the
elastic element's loss), and a motor that the output outran is back-driven. So the torque a
module reports is the actuator force MuJoCo applied, to the protocol's resolution.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..backend import PhysicsBackend, SplitStep
from ...world.ground_truth import GroundTruth
from ...module.signals import Inertial, Sensors
from ...world.solids import Scenery, Solid, matrix_quaternions
from ...module.motor import SeaMotors
from ...world.robots import SNAKE18, RobotSpec
from .model import compile_model, prefix
from .scene import SLAB_Z0, World3D
from .substeps import CompiledPeriod, compiled_available, numpy_period


_KINDS = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "cylinder",
          int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere"}


def _extents(kind: int, size) -> tuple[float, float, float]:
    """A geom's full extents along its own axes from MuJoCo's sizes (half-sizes for a box;
    radius and half-length for a capsule, whose caps add a radius at each end, or a cylinder;
    radius for a sphere)."""
    r = float(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return tuple(float(2 * x) for x in size[:3])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return (2 * r, 2 * r, 2 * float(size[1]) + 2 * r)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return (2 * r, 2 * r, 2 * float(size[1]))
    return (2 * r, 2 * r, 2 * r)


class MujocoBackend(SplitStep, PhysicsBackend, GroundTruth):
    def __init__(self, world: World3D | None = None, spec: RobotSpec = SNAKE18, *,
                 servo_rate: float = 200.0, initial_joints=None, compiled: bool = True):
        self.spec = spec
        self.n = spec.n_modules
        self.world = world or World3D("flat")
        self.model = compile_model(spec, self.world)
        self.data = mujoco.MjData(self.model)
        if self.model.nu != self.n:
            raise ValueError(f"the model has {self.model.nu} actuators, the robot {self.n} modules")
        self.physics_dt = float(self.model.opt.timestep)
        self.motors = SeaMotors(self.n, spring_k=spec.spring_k, servo_rate=servo_rate)
        self.k = self.motors.k
        jids = [self.model.joint(f"{prefix(spec)}j{i}").id for i in range(self.n)]
        self._qadr = np.array([self.model.jnt_qposadr[j] for j in jids])
        self._vadr = np.array([self.model.jnt_dofadr[j] for j in jids])
        # each module's moving body, and the first geom on it (its centre: the module's)
        self._bodies = np.array([self.model.jnt_bodyid[j] for j in jids])
        self._geoms = np.array([int(np.flatnonzero(self.model.geom_bodyid == b)[0])
                                for b in self._bodies])
        # each module's IMU: the addresses of its gyro's and accelerometer's 3 values, all the
        #   gyros' first; the substeps add them up (substeps.py), `inertial` averages the sums
        self._imu_adr = np.ascontiguousarray(np.concatenate([
            self.model.sensor_adr[self.model.sensor(f"{prefix(spec)}{kind}{i}").id] + np.arange(3)
            for kind in ("g", "acc") for i in range(self.n)]), dtype=np.int64)
        self._imu_sum = np.zeros(len(self._imu_adr))
        self._imu_steps = 0
        root = [j for j in range(self.model.njnt)
                if self.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self._root = int(self.model.jnt_bodyid[root[0]]) if root else 0
        self._platform = self.world.platform
        if initial_joints is not None:  # placed in a pose, motors and springs at rest there
            q = np.asarray(initial_joints, dtype=float)
            if q.shape != (self.n,):
                raise ValueError(f"need {self.n} joint angles, got shape {q.shape}")
            self.data.qpos[self._qadr] = q
            self.motors.theta_m = q.copy()
            self.motors.target = q.copy()
        mujoco.mj_forward(self.model, self.data)
        self._compiled = CompiledPeriod(self) if compiled and compiled_available() else None
        self._pending = None  # (theta, dt) of a step begun and not finished
        self.time = 0.0
        self.path = [self.centre_of_mass()]
        self.times = [0.0]

    def command(self, mode, target, velocity_ff, speed_limit, torque_limit) -> None:
        self.motors.command(mode, target, velocity_ff, speed_limit, torque_limit)

    def joint_angles(self) -> np.ndarray:
        return self.data.qpos[self._qadr].copy()

    def joint_rates(self) -> np.ndarray:
        return self.data.qvel[self._vadr].copy()

    def _begin(self, dt: float, wait: bool) -> None:
        """The period's substeps (SplitStep), compiled ones in the worker's thread unless
        `wait`."""
        self.finish_step()
        steps = max(1, int(round(dt / self.physics_dt)))
        theta = self.data.qpos[self._qadr]
        self.motors.begin()
        if self._compiled is not None:
            theta = self._compiled.start(theta, steps, self.physics_dt, wait)
        else:
            theta = numpy_period(self, theta, steps, self.physics_dt)
        self._pending = (theta, dt)
        self._imu_steps += steps
        self.time += steps * self.physics_dt

    def finish_step(self) -> None:
        if self._pending is None:
            return
        theta, dt = self._pending
        self._pending = None
        if self._compiled is not None:
            self._compiled.finish()
        self.motors.end(theta, dt)
        self.path.append(self.centre_of_mass())
        self.times.append(self.time)

    def slab_heights(self, steps: int, h: float) -> list:
        """The platform slab's top at the end of each of the next substeps (None each, with no
        platform)."""
        p = self._platform
        if p is None:
            return [None] * steps
        return [SLAB_Z0 + p.z(self.time + (i + 1) * h) for i in range(steps)]

    def sense(self) -> Sensors:
        return self.motors.sensors(self.joint_angles(), self.joint_rates())

    def inertial(self) -> Inertial:
        """MuJoCo's gyro and accelerometer on each module's IMU site (drives.add_imu),
        averaged over the physics steps since the last reading, as an IMU's digital filter
        averages its internal samples down to its output rate (a reading at one instant of
        the period would alias the gait's fast accelerations into a tilt); with no step
        since, the last step's."""
        if self._imu_steps:
            mean = self._imu_sum / self._imu_steps
            self._imu_sum[:] = 0.0
            self._imu_steps = 0
        else:
            mean = self.data.sensordata[self._imu_adr]
        gyro, acc = mean.reshape(2, self.n, 3)
        return Inertial(gyro.copy(), acc.copy())

    # ------------------------------------------------------------------ ground truth
    def spring_torque(self) -> np.ndarray:
        return self.motors.torque(self.joint_angles())

    def actuator_force(self) -> np.ndarray:
        """What MuJoCo applied through each module's actuator in the last substep."""
        return self.data.actuator_force.copy()

    @property
    def pegs(self):
        """The 3-D twin's peg board (sim.world.pegs), None in the other worlds."""
        return self.world.pegs

    def module_positions(self) -> np.ndarray:
        """(N, 3) module centres (the centre of each module's first geom)."""
        return self.data.geom_xpos[self._geoms].copy()

    def module_rotations(self) -> np.ndarray:
        """(N, 3, 3) each module's moving body's frame (its IMU site's)."""
        return self.data.xmat[self._bodies].reshape(self.n, 3, 3).copy()

    def scenery(self) -> Scenery:
        """Every geom but the floor (a viewer draws its own ground) and markers under 5 mm:
        the world body's (rocks) fixed, the others (the robot's, the platform's) moving; a
        geom on a module's moving body is that module's."""
        m, d = self.model, self.data
        module_of = {int(b): i for i, b in enumerate(self._bodies)}
        robot_root = int(m.body_rootid[self._bodies[0]])
        fixed, moving, self._solid_geoms = [], [], []
        for g in range(m.ngeom):
            kind = _KINDS.get(int(m.geom_type[g]))
            size = _extents(int(m.geom_type[g]), m.geom_size[g]) if kind else None
            if kind is None or max(size) < 0.005:
                continue
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
            body = int(m.geom_bodyid[g])
            if body == 0:
                quat = matrix_quaternions(d.geom_xmat[g])[0]
                fixed.append(Solid(name, kind, size, -1, False,
                                   tuple(np.round(np.r_[d.geom_xpos[g], quat], 6).tolist())))
            else:
                moving.append(Solid(name, kind, size, module_of.get(body, -1),
                                    int(m.body_rootid[body]) == robot_root))
                self._solid_geoms.append(g)
        return Scenery(fixed, moving, planar=False, modules=self.n)

    def solid_poses(self) -> np.ndarray:
        """(M, 7) poses of `scenery()`'s moving geoms now."""
        if not hasattr(self, "_solid_geoms"):
            self.scenery()
        g = self._solid_geoms
        return np.hstack([self.data.geom_xpos[g], matrix_quaternions(self.data.geom_xmat[g])])

    def centre_of_mass(self) -> np.ndarray:
        """The whole robot's centre of mass."""
        return self.data.subtree_com[self._root].copy()

    def trunk_roll(self) -> float:
        """The free body's roll about its x axis, rad (the hexapod's body tilt to the side)."""
        w, x, y, z = self.data.xquat[self._root]
        return float(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))

    def links_in_contact(self, floor_too: bool = False) -> int:
        """Modules touching the rocks now (and the floor, with floor_too)."""
        floor = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        touching = set()
        for c in self.data.contact[: self.data.ncon]:
            g1, g2 = int(c.geom1), int(c.geom2)
            if floor in (g1, g2) and not floor_too:
                continue
            for g in (g1, g2):
                b = int(self.model.geom_bodyid[g])
                if b in self._bodies:
                    touching.add(b)
        return len(touching)
