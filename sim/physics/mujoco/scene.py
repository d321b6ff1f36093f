"""The 3-D worlds' scenery as a MuJoCo `MjSpec`, apart from any robot (as MuJoCo Menagerie
keeps `scene.xml` apart from `robot.xml`): the physics options, a light, the floor, box rocks,
pegs and the hexapod's rising platform. `model.py` attaches a robot to it.

The floor's and the rocks' friction is the world's; the robot's skin has its own (its model's
file). MuJoCo takes the larger of two geoms' coefficients for their contact, unless one geom
has the higher `priority`: then its own are the contact's, and its solref. The floor, rocks
and pegs have, so the floor's coefficient is the world's `friction` even below the skin's, a
peg's contact with the skin has the sleeve-to-peg coefficient of the planar world
(sim.world.pegs.PEG_FRICTION), and the world's `contact_time` is every contact's with the scenery.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from ...world.pegs import PEG_FRICTION, PegArray

GROUND_FRICTION = 0.25  # the planar world's floor (docs/simulator.md)
ROLLING = (0.005, 0.0001)  # torsional and rolling friction: MuJoCo's defaults
TIMESTEP = 0.001  # s: 1 kHz physics
# Contacts are soft in MuJoCo: a constraint with the time constant of solref (its default,
# 20 ms) and damping ratio 1. The floor, rocks and pegs carry it (their priority makes theirs
# the contact's). So soft a contact lets a gait's drift on the isotropic floor fall to a third
# of the Coulomb limit (docs/simulator.md, "The two engines' floors"); a world can be given a
# harder one, with a physics step of at most half of it, as MuJoCo needs for stability.
CONTACT_TIME = 0.02  # s
# Friction cones are elliptic: the circular Coulomb cone, the same resistance to sliding in
# every direction, as the sleeve's is (docs/simulator.md, "The 3-D floor's friction cone").
# MuJoCo's pyramidal cone bounds the tangential force by a square in the contact frame, whose
# axes on a horizontal floor are the world's x and y: a module sliding at 45 degrees to them
# met mu / sqrt(2) (a box's stopping distance, tests/test_mujoco.py), so the floor was
# anisotropic in the world's frame and a snake's drift depended on its heading.
SLAB_HALF = (0.3, 0.12, 0.05)  # m: the platform's half-sizes
SLAB_Z0 = -SLAB_HALF[2]  # the platform's centre while its top is flush with the floor
FLOOR_SIZE = (20.0, 20.0, 0.1)  # m: half-extents of the plane, as drawn
PEG_HEIGHT = 0.15  # m: three times the body's diameter, so the snake meets a peg's side only


@dataclass(frozen=True)
class Rock:
    """A box-shaped rock: centre (m), half-sizes (m), yaw (rad)."""

    centre: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float = 0.0

    @property
    def reach(self) -> float:
        """How far the box's furthest corner lies from its centre in the floor's plane: its
        half-diagonal, whatever its yaw."""
        return math.hypot(self.half[0], self.half[1])


@dataclass(frozen=True)
class Platform:
    """A slab flush with the floor that rises by `height` m over `rise_time` s from `start` s
    (a mocap body: it moves whatever stands on it); `friction` is its surface's."""

    height: float = 0.03
    start: float = 3.0
    rise_time: float = 0.5
    friction: float = 1.0

    def z(self, t: float) -> float:
        """The slab's top above the floor at time t."""
        return self.height * min(1.0, max(0.0, (t - self.start) / self.rise_time))


@dataclass(frozen=True)
class World3D:
    name: str
    rocks: tuple[Rock, ...] = field(default_factory=tuple)
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # where the robot's origin is placed
    friction: float = GROUND_FRICTION
    platform: Platform | None = None
    pegs: PegArray | None = None  # upright cylinders PEG_HEIGHT tall (sim.world.pegs)
    peg_friction: float = PEG_FRICTION
    contact_time: float = CONTACT_TIME  # s: the contacts' solref time constant
    timestep: float = TIMESTEP  # s: the physics step

    def __post_init__(self):
        if not self.timestep > 0 or not self.contact_time >= 2 * self.timestep:
            raise ValueError(f"the contact time constant ({self.contact_time:g} s) must be at "
                             f"least twice the physics step ({self.timestep:g} s)")


def with_contacts(world: World3D, contact_time: float, timestep: float | None = None
                  ) -> World3D:
    """`world` with contacts of time constant `contact_time` s, and a physics step of
    `timestep` (the world's by default) or half the contact time, whichever is less (a harder
    contact needs a finer step)."""
    step = world.timestep if timestep is None else timestep
    return replace(world, contact_time=contact_time, timestep=min(step, contact_time / 2))


def friction(sliding: float) -> list[float]:
    """A geom's friction triple: `sliding`, then MuJoCo's torsional and rolling defaults."""
    return [sliding, *ROLLING]


def scene(world: World3D, platform_y: float = 0.0) -> mujoco.MjSpec:
    """The world's scenery; the platform, if any, is centred at `platform_y` across."""
    spec = mujoco.MjSpec()
    spec.modelname = world.name
    spec.compiler.degree = False
    spec.option.timestep = world.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC  # isotropic Coulomb (the comment at the top)
    top = spec.worldbody
    # the scenery's surfaces set their contacts' parameters (the comment at the top)
    surface = {"priority": 1, "solref": [world.contact_time, 1.0]}
    top.add_light(pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    top.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=list(FLOOR_SIZE),
                 friction=friction(world.friction), rgba=[0.8, 0.8, 0.8, 1], **surface)
    for i, rock in enumerate(world.rocks):
        top.add_geom(name=f"rock{i}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(rock.centre),
                     size=list(rock.half), quat=[np.cos(rock.yaw / 2), 0, 0, np.sin(rock.yaw / 2)],
                     friction=friction(world.friction), rgba=[0.55, 0.5, 0.45, 1], **surface)
    if world.pegs is not None:
        half = PEG_HEIGHT / 2
        for i, (x, y) in enumerate(world.pegs.centres):
            top.add_geom(name=f"peg{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                         pos=[float(x), float(y), half], size=[world.pegs.radius, half, 0],
                         friction=friction(world.peg_friction), rgba=[0.55, 0.55, 0.55, 1],
                         **surface)
    if world.platform is not None:
        slab = top.add_body(name="platform", mocap=True, pos=[0, platform_y, SLAB_Z0])
        slab.add_geom(name="slab", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(SLAB_HALF),
                      friction=friction(world.platform.friction), rgba=[0.4, 0.6, 0.4, 1])
    return spec
