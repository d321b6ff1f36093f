"""The 18-module snake as a MuJoCo `MjSpec`, without a world: it lies straight along -x from
its head's front face at the origin, resting on z = 0.

Module i (0 = head) is one capsule body spanning exactly its length L from its head-side face,
where its hinge j{i} turns it relative to module i - 1; module 0's hinge turns it relative to a
massless head cap, which hangs from a free joint. Index 0, 2, ... (the odd modules of
docs/simulator.md's 1-based count) turn about the body's z axis (lateral, in the plane of the
floor), index 1, 3, ... about y (dorsal). Joint i's angle is module i's rotation relative to the
body in front of it, positive anticlockwise about its axis, as the planar world's. Joint damping
is the elastic element's loss. Neighbours do not collide with each other. Each module's IMU sits
at its centre, its axes the module's (x towards the head, z up when the snake lies flat).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ...world.robots import SNAKE18, RobotSpec
from .drives import add_drives, add_imu
from .scene import GROUND_FRICTION, friction

SPRING_DAMPING = 0.02  # N m s / rad, the elastic element's loss, as the planar world's
SKIN_FRICTION = GROUND_FRICTION  # the modules' shell against the floor, as the planar world's
JOINT_RANGE = (-math.pi / 2, math.pi / 2)  # rad


def axes(n_modules: int) -> np.ndarray:
    """Each module's hinge axis in its body frame: z (lateral) for index 0, 2, ..., y (dorsal)
    for 1, 3, ..."""
    out = np.zeros((n_modules, 3))
    out[0::2, 2] = 1.0
    out[1::2, 1] = 1.0
    return out


def snake(spec: RobotSpec = SNAKE18) -> mujoco.MjSpec:
    """The snake `spec` describes, with its actuators and sensors (drives.py)."""
    L, r, m = spec.module_length, spec.module_diameter / 2, spec.module_mass
    model = mujoco.MjSpec()
    model.modelname = spec.name
    model.compiler.degree = False
    head = model.worldbody.add_body(name="head", pos=[0, 0, r])
    head.add_freejoint(name="root")
    head.add_geom(name="cap", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.002, 0, 0], mass=0.001,
                  contype=0, conaffinity=0)
    parent = head
    for i, axis in enumerate(axes(spec.n_modules)):
        body = parent.add_body(name=f"m{i}", pos=[0, 0, 0] if i == 0 else [-L, 0, 0])
        body.add_joint(name=f"j{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis),
                       range=list(JOINT_RANGE), damping=SPRING_DAMPING)
        body.add_geom(name=f"g{i}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      fromto=[-r, 0, 0, -L + r, 0, 0], size=[r, 0, 0], mass=m,
                      friction=friction(SKIN_FRICTION),
                      rgba=[0.85 if i % 2 == 0 else 0.95, 0.35, 0.1, 1])
        add_imu(body, model, i, (-L / 2, 0, 0))  # at the module's centre
        parent = body
    model.add_exclude(bodyname1="head", bodyname2="m0")
    for i in range(spec.n_modules - 1):
        model.add_exclude(bodyname1=f"m{i}", bodyname2=f"m{i + 1}")
    add_drives(model, spec.n_modules)
    return model
