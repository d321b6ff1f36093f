"""Every world the simulated modules can stand in, in one registry: how a spec is written, what
it is, which engine runs it, which robot it holds, and whether it takes pushes. The engines are
imported only when a world of theirs is built (pymunk for the planar worlds, MuJoCo for the
3-D ones), so naming, checking and listing worlds costs neither.

    build("pegs:3", SNAKE18)          # the snake among a seeded random peg board (pymunk)
    build("platform:0.03", HEXAPOD12) # the hexapod on its rising slab (MuJoCo)
    build("ideal", SNAKE18)           # independent joints, no world
"""

from __future__ import annotations

from dataclasses import dataclass

from .physics.backend import PhysicsBackend
from .world.pegs import planar
from .world.robots import RobotSpec
from .physics.backend import ideal_backend


@dataclass(frozen=True)
class WorldKind:
    name: str  # the spec's first word
    usage: str  # how a spec of it is written
    about: str  # what it is, for help texts
    engine: str  # "ideal", "planar" (pymunk) or "mujoco"
    robots: tuple[str, ...]  # the robots it can hold
    pushes: bool = False  # takes planar pushes (sim.physics.planar.push)


KINDS: dict[str, WorldKind] = {k.name: k for k in (
    WorldKind("ideal", "ideal", "independent joints, no world", "ideal", ("snake18", "hexapod12")),
    WorldKind("free", "free", "the planar floor, no pegs", "planar", ("snake18",), True),
    WorldKind("pegs", "pegs:SEED[:SPACING[:RADIUS]]", "a seeded random peg board", "planar",
              ("snake18",), True),
    WorldKind("lattice", "lattice:SPACING[:JITTER]", "a square peg lattice", "planar",
              ("snake18",), True),
    WorldKind("hex", "hex:SPACING[:JITTER]", "a hexagonal peg lattice", "planar",
              ("snake18",), True),
    WorldKind("flat", "flat", "the 3-D floor", "mujoco", ("snake18",)),
    WorldKind("rock", "rock", "one rock under the back half of the body (Fig. 6)", "mujoco",
              ("snake18",)),
    WorldKind("rocks", "rocks:SEED[:COUNT]", "a seeded rock pile around the body (Fig. 7)",
              "mujoco", ("snake18",)),
    WorldKind("free3d", "free3d", "the planar floor's 3-D twin: the 3-D floor, the planar "
              "start", "mujoco", ("snake18",)),
    WorldKind("pegs3d", "pegs3d:SEED[:SPACING[:RADIUS]]", "a peg board's 3-D twin: the same "
              "pegs as pegs:SEED, upright cylinders", "mujoco", ("snake18",)),
    WorldKind("lattice3d", "lattice3d:SPACING[:JITTER]", "a square lattice's 3-D twin",
              "mujoco", ("snake18",)),
    WorldKind("hex3d", "hex3d:SPACING[:JITTER]", "a hexagonal lattice's 3-D twin", "mujoco",
              ("snake18",)),
    WorldKind("platform", "platform[:HEIGHT[:AT]]", "a slab under the left feet that rises "
              "(Fig. 9)", "mujoco", ("hexapod12",)),
)}


def kind(spec: str) -> WorldKind:
    """The kind of a world spec; ValueError names the known ones."""
    try:
        return KINDS[spec.partition(":")[0]]
    except KeyError:
        raise ValueError(f"world {spec!r}: expected {usage()}") from None


def is_3d(spec: str) -> bool:
    return kind(spec).engine == "mujoco"


def usage(robot: str | None = None) -> str:
    """Every spec a robot's worlds take (all robots' with None), for help texts."""
    return " | ".join(k.usage for k in KINDS.values() if robot is None or robot in k.robots)


def describe(robot: str | None = None) -> str:
    """The worlds with what each is: a help text's longer form."""
    return "; ".join(f"{k.usage} ({k.about}; {'/'.join(k.robots)})" for k in KINDS.values()
                     if robot is None or robot in k.robots)


def build(spec: str, robot: RobotSpec, physics_dt: float = 0.001, **options) -> PhysicsBackend:
    """The backend that runs world `spec` for `robot`. Options go to the engine's backend: the
    planar world takes its floor's and body's (ground_friction, initial_joints, record_every,
    ...), the 3-D worlds initial_joints and contact_time (s, the contacts' softness; the physics
    step becomes at most half of it), and the peg worlds' twins also ground_friction and
    peg_friction."""
    k = kind(spec)
    if robot.name not in k.robots:
        raise ValueError(f"world {spec!r} holds the {' or the '.join(k.robots)}, not the "
                         f"{robot.name} (the {robot.name}'s worlds: {usage(robot.name)})")
    if k.engine == "ideal":
        if options:
            raise ValueError(f"the ideal joints take no world options, not {sorted(options)}")
        return ideal_backend(robot, physics_dt)
    if k.engine == "planar":
        from .physics.planar import PlanarBackend
        from .world.pegs import parse_board
        return PlanarBackend(parse_board(spec), robot, physics_dt=physics_dt, **options)
    twin = planar(spec) is not None  # a peg world's 3-D twin takes the planar one's frictions
    allowed = {"initial_joints", "contact_time"} | (
        {"ground_friction", "peg_friction"} if twin else set())
    unknown = set(options) - allowed
    if unknown:
        raise ValueError(f"the 3-D worlds take {', '.join(sorted(allowed))} only, not "
                         f"{sorted(unknown)}")
    from dataclasses import replace

    from .physics.mujoco.backend import MujocoBackend
    from .physics.mujoco.scene import with_contacts
    from .physics.mujoco.worlds import parse_world_3d
    world = parse_world_3d(spec)
    physics = {"friction": options.pop("ground_friction", world.friction),
               "peg_friction": options.pop("peg_friction", world.peg_friction)}
    if not all(v >= 0 for v in physics.values()):
        raise ValueError(f"frictions must be non-negative, got {physics}")
    contact = options.pop("contact_time", None)
    world = replace(world, **physics)
    world = (replace(world, timestep=physics_dt) if contact is None
             else with_contacts(world, float(contact), physics_dt))
    return MujocoBackend(world, robot, **options)
