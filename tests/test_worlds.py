"""The one registry of world specs (sim.worlds): kinds, help texts, building, and engines
imported only when a world of theirs is built."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sim import worlds
from sim.physics.backend import IdealBackend
from sim.world.ground_truth import GroundTruth
from sim.world.robots import HEXAPOD12, SNAKE18


def test_every_kind_parses_and_says_what_it_holds():
    assert worlds.kind("pegs:3:0.3").engine == "planar" and worlds.kind("pegs:3").pushes
    assert worlds.is_3d("rocks:2") and not worlds.is_3d("free") and not worlds.is_3d("ideal")
    assert worlds.usage("hexapod12") == "ideal | platform[:HEIGHT[:AT]]"
    assert "rocks:SEED[:COUNT]" in worlds.usage() and "Fig. 7" in worlds.describe("snake18")
    with pytest.raises(ValueError, match="world 'moon': expected ideal \\| free"):
        worlds.kind("moon")


def test_build_gives_each_engine_and_refuses_the_wrong_robot():
    assert isinstance(worlds.build("ideal", HEXAPOD12), IdealBackend)
    planar = worlds.build("lattice:0.3", SNAKE18, ground_friction=0.1)
    assert isinstance(planar, GroundTruth) and len(planar.world.pegs) > 0
    assert planar.metadata()["radius"] == "0.03"
    with pytest.raises(ValueError, match="holds the snake18, not the hexapod12"):
        worlds.build("rocks:2", HEXAPOD12)
    with pytest.raises(ValueError, match="initial_joints only"):
        worlds.build("flat", SNAKE18, ground_friction=0.1)
    with pytest.raises(ValueError, match="no world options"):
        worlds.build("ideal", SNAKE18, record_every=1)


def test_naming_worlds_imports_no_physics_engine():
    code = ("import sys; from sim import worlds; worlds.usage(); worlds.kind('rocks:1'); "
            "print('pymunk' in sys.modules, 'mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
