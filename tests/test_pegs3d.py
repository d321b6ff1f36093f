"""The planar peg worlds' 3-D twins (issue 31): the same boards from the same generator and
seed, the snake where the planar world starts it, the planar world's sleeve-to-peg friction,
and the options a sweep gives them."""

from __future__ import annotations

import argparse

import numpy as np
from controller.observation import Observation
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("pymunk")

from sim import worlds  # noqa: E402
from sim.world.pegs import PEG_FRICTION, PegArray, front_half_outside, parse_board  # noqa: E402
from sim.world.robots import SNAKE18  # noqa: E402
from sim.module.signals import POSITION  # noqa: E402
from tools.experiments import fig10, physics, sweep  # noqa: E402

N = 18


@pytest.mark.parametrize("spec", ["pegs:1100", "pegs:7:0.3:0.02", "lattice:0.25", "hex:0.3:0.1"])
def test_a_twin_holds_the_planar_boards_pegs_and_starts_the_snake_where_it_does(spec):
    kind, _, rest = spec.partition(":")
    planar = worlds.build(spec, SNAKE18)
    twin = worlds.build(f"{kind}3d:{rest}", SNAKE18)
    assert len(twin.pegs) == len(planar.pegs) > 0
    assert np.array_equal(twin.pegs.centres, planar.pegs.centres)
    assert twin.pegs.radius == planar.pegs.radius
    assert np.abs(twin.module_positions()[:, :2] - planar.module_positions()).max() < 1e-9
    assert sum(twin.model.geom(i).name.startswith("peg") for i in range(twin.model.ngeom)) \
        == len(planar.pegs)


def test_the_free_twin_has_no_pegs_and_never_ends_a_trial():
    be = worlds.build("free3d", SNAKE18)
    assert len(be.pegs) == 0 and fig10._ended(be) is None
    assert worlds.build("flat", SNAKE18).pegs is None


def test_the_pegs_touch_the_skin_with_the_planar_sleeve_to_peg_friction():
    from controller.registry import build
    be = worlds.build("pegs3d:1100", SNAKE18)
    ctl = build("serpenoid")
    target, seen = ctl.reset(), set()
    for k in range(800):
        be.command(np.full(N, POSITION), min(1.0, k / 100) * target, np.zeros(N),
                   np.full(N, 6.0), np.full(N, 7.0))
        be.step(0.01)
        target = ctl.step(Observation.of_torque(np.zeros(N)), 0.01)
        for c in be.data.contact[: be.data.ncon]:
            names = be.model.geom(c.geom1).name + be.model.geom(c.geom2).name
            seen.add(("peg" if "peg" in names else "floor" if "floor" in names else "other",
                      round(float(c.friction[0]), 6)))
    assert ("peg", PEG_FRICTION) in seen and ("floor", 0.25) in seen
    assert {f for kind, f in seen if kind == "peg"} == {PEG_FRICTION}


def test_a_twin_takes_the_planar_worlds_frictions_and_every_3d_world_a_contact_time():
    be = worlds.build("pegs3d:1100", SNAKE18, ground_friction=0.1, peg_friction=0.3)
    assert be.model.geom("floor").friction[0] == 0.1 and be.model.geom("peg0").friction[0] == 0.3
    hard = worlds.build("rocks:2100", SNAKE18, contact_time=0.0005)
    assert hard.physics_dt == 0.00025 and hard.model.geom("rock0").solref[0] == 0.0005
    assert worlds.build("flat", SNAKE18).model.geom("floor").solref[0] == 0.02
    with pytest.raises(ValueError, match="initial_joints only"):
        worlds.build("rocks:2100", SNAKE18, peg_friction=0.3)  # not a peg world's twin
    with pytest.raises(ValueError, match="non-negative"):
        worlds.build("pegs3d:1100", SNAKE18, peg_friction=-1.0)
    with pytest.raises(ValueError, match="twice the physics step"):
        worlds.build("flat", SNAKE18, physics_dt=0.02)


def test_a_bad_twin_spec_says_what_one_looks_like():
    with pytest.raises(ValueError, match="pegs3d:SEED"):
        worlds.build("pegs3d:1:2:3:4", SNAKE18)
    with pytest.raises(ValueError, match="'pegs3d:abc'"):
        worlds.build("pegs3d:abc", SNAKE18)
    with pytest.raises(ValueError, match="free3d"):
        worlds.build("lattice3d", SNAKE18)


def test_the_front_half_leaves_the_hull_once_every_front_module_is_out():
    square = PegArray(np.array([[0.0, -1.0], [2.0, -1.0], [2.0, 1.0], [0.0, 1.0]]), 0.03, "square")
    body = np.column_stack([np.linspace(1.5, 0.5, 18), np.zeros(18)])
    assert not front_half_outside(square, body)
    body[:9, 0] += 2.0  # the front half past the far side, the back half still inside
    assert front_half_outside(square, body)
    body[8, 0] = 1.9  # one front module still inside
    assert not front_half_outside(square, body)
    assert not front_half_outside(parse_board("free"), body)  # no hull, no end


def test_physics_names_the_twin_and_keeps_the_engines_results_apart():
    assert physics.twin("pegs:1100", "planar") == "pegs:1100"
    assert physics.twin("pegs:3000:0.15:0.03", "mujoco") == "pegs3d:3000:0.15:0.03"
    assert physics.twin("free", "mujoco") == "free3d"
    assert physics.folder_suffix("planar") == "" and physics.folder_suffix("mujoco") == "-3d"
    assert physics.folder_suffix("mujoco", 0.0005) == "-3d-contact0.0005"
    with pytest.raises(ValueError, match="--physics mujoco"):
        physics.contact_time_of(argparse.Namespace(physics=None, contact_time=0.001))
    with pytest.raises(ValueError):
        physics.twin("pegs:1", "bullet")
    assert physics.folder_suffix("planar", None, 60.0) == "-drag60"
    assert physics.world_options({"floor_drag": 60.0}) == {"ground_drag": 60.0}
    with pytest.raises(ValueError, match="planar engine"):
        physics.floor_drag_of(argparse.Namespace(physics="mujoco", floor_drag=1.0))
    grid = sweep.load_grid(None, argparse.Namespace(physics="mujoco", contact_time=0.001))
    planar = sweep.grid_trials(sweep.load_grid(None, argparse.Namespace()), "x")[0]
    twin = sweep.grid_trials(grid, "x")[0]
    assert twin.key != planar.key and twin.params["physics"] == "mujoco"
    assert sweep.world_of(twin.params) == ("pegs3d:3000:0.25:0.03", {"contact_time": 0.001})
    assert 'physics = "mujoco"' in sweep.grid_toml(grid) and "contact_time = 0.001" in \
        sweep.grid_toml(grid)
