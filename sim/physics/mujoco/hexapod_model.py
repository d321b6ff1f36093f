"""The 12-joint hexapod as a MuJoCo `MjSpec`, without a world: standing over the origin, feet
just above z = 0 in eq. (19)'s shape at A = 0.5.

Legs 0, 1, 2 are on the left (+y) front to back, 3, 4, 5 on the right; leg i's proximal pitch
module is joint 2i, its distal one 2i + 1 (HexapodLegs' order, eq. 19). Each leg leaves the body
sideways with its yaw fixed. The proximal module pitches the upper leg about the body's x axis,
positive pushing the foot down. The distal module turns the lower leg the same way, and at 0 the
lower leg hangs straight down from the knee. So eq. (19)'s shape theta = A (1, -1) keeps the
lower leg vertical, and a larger A stands the body taller.
"""

from __future__ import annotations

import math

import mujoco

from ...world.robots import HEXAPOD12, RobotSpec
from .drives import add_drives, add_imu
from .scene import GROUND_FRICTION, friction
from .snake_model import SPRING_DAMPING

BODY_HALF = (0.15, 0.09, 0.025)  # m
BODY_MASS = 1.2  # kg: frame, battery and electronics
UPPER, LOWER = 0.10, 0.12  # m: hip to knee, knee to toe
HIP_X = (0.12, 0.0, -0.12)  # m: the hips along the body, front to back
FOOT_RADIUS, FOOT_MASS = 0.015, 0.01  # m, kg
FOOT_FRICTION = 1.0  # rubber feet
SKIN_FRICTION = GROUND_FRICTION  # the body's and the legs' shells
JOINT_RANGE = (-1.2, 1.2)  # rad
STANDING_A = 0.5  # eq. (19)'s amplitude the trunk's height is set for
# across the body, about where the left feet stand (UPPER cos(A) out of the side at A = 0.5)
LEFT_FEET_Y = BODY_HALF[1] + 0.9 * UPPER


def _leg(model: mujoco.MjSpec, trunk: mujoco.MjsBody, i: int, radius: float, mass: float
         ) -> None:
    """Leg i: the upper leg on joint 2i at its hip, the shin and foot on joint 2i + 1, each
    module's IMU at its joint."""
    side = 1.0 if i < 3 else -1.0
    # positive rotation turns the outward leg downward: about -x on the left, +x on the right
    axis = [-side, 0, 0]
    hinge = dict(type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis, range=list(JOINT_RANGE),
                 damping=SPRING_DAMPING)
    capsule = dict(type=mujoco.mjtGeom.mjGEOM_CAPSULE, mass=mass, rgba=[0.2, 0.4, 0.8, 1],
                   friction=friction(SKIN_FRICTION))
    hip = trunk.add_body(name=f"leg{i}", pos=[HIP_X[i % 3], side * BODY_HALF[1], 0])
    hip.add_joint(name=f"j{2 * i}", **hinge)
    add_imu(hip, model, 2 * i, (0, 0, 0))
    hip.add_geom(name=f"upper{i}", fromto=[0, 0, 0, 0, side * UPPER, 0], size=[radius * 0.6, 0, 0],
                 **capsule)
    shin = hip.add_body(name=f"shin{i}", pos=[0, side * UPPER, 0])
    shin.add_joint(name=f"j{2 * i + 1}", **hinge)
    add_imu(shin, model, 2 * i + 1, (0, 0, 0))
    shin.add_geom(name=f"lower{i}", fromto=[0, 0, 0, 0, 0, -LOWER], size=[radius * 0.5, 0, 0],
                  **capsule)
    shin.add_geom(name=f"foot{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0, 0, -LOWER],
                  size=[FOOT_RADIUS, 0, 0], mass=FOOT_MASS, friction=friction(FOOT_FRICTION))


def hexapod(spec: RobotSpec = HEXAPOD12) -> mujoco.MjSpec:
    """The hexapod `spec` describes, with its actuators and sensors (drives.py)."""
    model = mujoco.MjSpec()
    model.modelname = spec.name
    model.compiler.degree = False
    height = UPPER * math.sin(STANDING_A) + LOWER + 0.02  # feet 2 cm above the floor
    trunk = model.worldbody.add_body(name="trunk", pos=[0, 0, height])
    trunk.add_freejoint(name="root")
    trunk.add_geom(name="body", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(BODY_HALF),
                   mass=BODY_MASS, friction=friction(SKIN_FRICTION), rgba=[0.3, 0.3, 0.35, 1])
    for i in range(6):
        _leg(model, trunk, i, spec.module_diameter / 2, spec.module_mass)
    add_drives(model, spec.n_modules)
    return model
