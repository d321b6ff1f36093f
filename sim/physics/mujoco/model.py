"""A 3-D model: a robot's `MjSpec` (snake_model.py, hexapod_model.py) attached to a world's
scenery (scene.py) at the world's start, compiled.

    model = compile_model(SNAKE18, parse_world_3d("rock"))
    print(build(SNAKE18, world).to_xml())  # the MJCF, for MuJoCo's own viewer

The robot's names carry its prefix in the whole model (`snake18/j0`), as dm_control's do.
"""

from __future__ import annotations

from typing import Callable

import mujoco

from ...world.robots import RobotSpec
from .hexapod_model import LEFT_FEET_Y, hexapod
from .scene import World3D, scene
from .snake_model import snake

ROBOTS: dict[str, Callable[[RobotSpec], mujoco.MjSpec]] = {"snake18": snake, "hexapod12": hexapod}


def robot(spec: RobotSpec) -> mujoco.MjSpec:
    """The robot's model alone."""
    builder = ROBOTS.get(spec.name)
    if builder is None:
        raise ValueError(f"no 3-D model of {spec.name}; there are {', '.join(ROBOTS)}")
    return builder(spec)


def build(spec: RobotSpec, world: World3D | None = None) -> mujoco.MjSpec:
    """The robot on `world` (a flat floor by default), placed at `world.start`."""
    world = world or World3D("flat")
    if world.platform is not None and spec.name != "hexapod12":
        raise ValueError("the rising platform is the hexapod's world")
    whole = scene(world, platform_y=LEFT_FEET_Y)
    whole.modelname = f"{spec.name}-{world.name}"
    frame = whole.worldbody.add_frame(pos=list(world.start))
    whole.attach(robot(spec), frame=frame, prefix=prefix(spec))
    return whole


def prefix(spec: RobotSpec) -> str:
    """What the robot's element names carry in the whole model: `snake18/j0` is joint j0."""
    return f"{spec.name}/"


def compile_model(spec: RobotSpec, world: World3D | None = None) -> mujoco.MjModel:
    """`build(spec, world)`, compiled."""
    return build(spec, world).compile()
