"""3-D world specs for the command line: `flat`, `rock` (one rock, the snake's front half over
its edge: Fig. 6), `rocks:SEED[:N]` (a seeded pile of N box rocks ahead of the snake, rubble
for Fig. 7), `platform[:HEIGHT[:AT]]` (the hexapod's floor with a slab under its left feet
that rises HEIGHT m, 0.03 by default, at AT s, 3 by default: Fig. 9), and the planar peg
worlds' twins: `free3d`, `pegs3d:SEED[:SPACING[:RADIUS]]`, `lattice3d:SPACING[:JITTER]` and
`hex3d:SPACING[:JITTER]`, the same boards from the same generator and seeds (sim.world.pegs)."""

from __future__ import annotations

import numpy as np

from ...world.pegs import BOARD_HELP, BOARD_HELP_3D, PegArray, for_snake, head_x, parse_board, planar
from ...world.robots import SNAKE18, RobotSpec
from .scene import Platform, Rock, World3D

HELP = "flat | rock | rocks:SEED[:COUNT] | platform[:HEIGHT[:AT]] | " + BOARD_HELP_3D


def single_rock(spec: RobotSpec = SNAKE18) -> World3D:
    """A flat-topped rock 0.12 m high under the back half of the body; the front half sticks
    out over its edge (cantilevered), with the floor 0.12 m below it."""
    length = spec.body_length
    h = 0.12
    rock = Rock((-0.75 * length, 0.0, h / 2), (0.25 * length + 0.05, 0.3, h / 2))
    return World3D("rock", (rock,), start=(0.0, 0.0, h))


def rock_pile(seed: int, count: int = 80, spec: RobotSpec = SNAKE18) -> World3D:
    """`count` boxes 2 to 8 cm high, 4 to 15 cm across, random yaw, scattered (seeded) over
    3 m x 1.2 m around the snake: from a body length behind its tail to 1.5 m ahead of its
    head. None overlaps the lane the straight snake lies in at the start, so the body starts
    among the rocks, not inside one."""
    if count < 1:
        raise ValueError(f"a rock pile needs at least one rock, not {count}")
    rng = np.random.default_rng(seed)
    length = spec.body_length
    lane = spec.module_diameter / 2 + 0.01
    rocks = []
    while len(rocks) < count:
        half = (rng.uniform(0.02, 0.075), rng.uniform(0.02, 0.075), rng.uniform(0.01, 0.04))
        yaw = float(rng.uniform(0, np.pi))
        centre = (rng.uniform(-1.5 * length, 1.5), rng.uniform(-0.6, 0.6), half[2])
        rock = Rock(centre, half, yaw)
        reach = rock.reach
        if centre[0] - reach < 0.0 and centre[0] + reach > -length and abs(centre[1]) < reach + lane:
            continue  # would cut into the snake where it lies
        rocks.append(rock)
    return World3D(f"rocks-{seed}", tuple(rocks))


def peg_world(board: PegArray, name: str, spec: RobotSpec = SNAKE18) -> World3D:
    """A planar board's 3-D twin: the same pegs, cleared from the straight snake's lane as the
    planar world clears them, and the snake placed where the planar world places it."""
    cleared = for_snake(board, spec.n_modules, spec.module_length, spec.module_diameter / 2)
    return World3D(name, pegs=cleared, start=(head_x(spec.n_modules, spec.module_length), 0.0, 0.0))


def parse_world_3d(spec: str) -> World3D:
    kind, _, rest = spec.partition(":")
    args = rest.split(":") if rest else []
    board_spec = planar(spec)
    if board_spec is not None:
        try:
            board = parse_board(board_spec)
        except ValueError as exc:
            raise ValueError(str(exc).replace(repr(board_spec), repr(spec), 1)
                             .replace(BOARD_HELP, BOARD_HELP_3D)) from None
        return peg_world(board, f"{kind}-{rest.replace(':', '-')}" if rest else kind)
    try:
        if kind == "flat" and not args:
            return World3D("flat")
        if kind == "rock" and not args:
            return single_rock()
        if kind == "rocks" and 1 <= len(args) <= 2:
            return rock_pile(int(args[0]), *(int(a) for a in args[1:]))
        if kind == "platform" and len(args) <= 2:
            values = [float(a) for a in args]
            if any(v < 0 for v in values):
                raise ValueError("height and time must be non-negative")
            return World3D("platform", platform=Platform(*values), friction=1.0)
    except ValueError as exc:
        raise ValueError(f"world {spec!r}: {exc}") from None
    raise ValueError(f"world {spec!r}: expected {HELP}")
