"""The 3-D backend (MuJoCo): its model, its SEA, its worlds, and the daemon on it."""

from __future__ import annotations

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest

from controller.registry import build
from controller.observation import Observation
from sea_modules import ModuleGroup
from sim.bus.inprocess import pair
from sim.physics.mujoco.backend import MujocoBackend
from sim.physics.mujoco import model as models
from sim.physics.mujoco.model import compile_model
from sim.physics.mujoco.worlds import parse_world_3d
from sim.physics.mujoco.snake_model import axes
from sim.world.robots import SNAKE18
from sim.bus.server import SimulatedModules
from tools.cli import main


def test_the_snake_model_follows_the_spec():
    model = compile_model(SNAKE18)
    n, L, r = SNAKE18.n_modules, SNAKE18.module_length, SNAKE18.module_diameter / 2
    assert model.nu == n and model.njnt == n + 1  # the free joint, then one hinge per module
    assert model.nsensor == 4 * n  # angle, force, and the IMU's gyro and accelerometer
    for i in range(n):
        jid = model.joint(f"snake18/j{i}").id
        axis = model.jnt_axis[jid]
        assert np.allclose(axis, [0, 0, 1] if i % 2 == 0 else [0, 1, 0])  # alternating
        assert np.allclose(model.jnt_range[jid], [-math.pi / 2, math.pi / 2])  # radians
        assert model.actuator_trnid[i, 0] == jid and model.actuator_gear[i, 0] == 1.0
        bid = model.body(f"snake18/m{i}").id
        assert model.body_mass[bid] == pytest.approx(SNAKE18.module_mass)
        if i:
            assert np.allclose(model.body_pos[bid], [-L, 0, 0])  # modules a length apart
        gid = model.geom(f"snake18/g{i}").id
        assert model.geom_size[gid, 0] == pytest.approx(r)
        # a capsule's half-length plus its radius: the module spans exactly L
        assert 2 * (model.geom_size[gid, 1] + r) == pytest.approx(L)
    assert np.array_equal(axes(4), [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, 1, 0]])


def _slide_distance(heading_deg: float) -> float:
    """How far a module-sized box, set sliding at 1 m/s on the 3-D worlds' floor (the real
    scene spec, its options and friction), goes before it stops."""
    from sim.physics.mujoco.scene import GROUND_FRICTION, friction, scene
    spec = scene(parse_world_3d("flat"))
    box = spec.worldbody.add_body(name="box", pos=[0, 0, 0.0255])
    box.add_freejoint()
    box.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.032, 0.025, 0.025], mass=0.205,
                 friction=friction(GROUND_FRICTION))
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(200):  # settle onto the floor
        mujoco.mj_step(model, data)
    a = math.radians(heading_deg)
    data.qvel[:2] = [math.cos(a), math.sin(a)]
    start = data.qpos[:2].copy()
    for _ in range(2000):
        mujoco.mj_step(model, data)
        if np.hypot(*data.qvel[:2]) < 1e-4:
            break
    return float(np.hypot(*(data.qpos[:2] - start)))


def test_the_3d_floor_resists_sliding_alike_in_every_direction():
    """Isotropic Coulomb friction: a sliding box stops in v^2 / (2 mu g) whatever its heading.
    MuJoCo's pyramidal cone failed this (mu / sqrt(2) at 45 degrees to the world's axes: 0.288
    m against 0.204 m); the elliptic cone passes (docs/simulator.md)."""
    from sim.physics.mujoco.scene import GROUND_FRICTION
    expected = 1.0 / (2 * GROUND_FRICTION * 9.81)
    for heading in (0.0, 22.5, 45.0, 135.0):
        assert _slide_distance(heading) == pytest.approx(expected, rel=0.01), heading


def test_the_robot_is_a_model_apart_from_its_scene():
    """Each robot compiles alone, with no floor; on a world it keeps its parts under its
    prefix, beside the world's floor and rocks, placed at the world's start; and the MJCF the
    whole spec writes compiles back to the same model."""
    alone = models.robot(SNAKE18).compile()
    assert alone.nu == 18 and alone.ngeom == 19 and alone.nbody == 20  # cap, 18 modules
    assert "floor" not in [alone.geom(g).name for g in range(alone.ngeom)]
    world = parse_world_3d("rock")
    whole = models.build(SNAKE18, world)
    model = whole.compile()
    assert model.ngeom == alone.ngeom + 1 + len(world.rocks)
    head = model.body("snake18/head").id
    assert np.allclose(model.body_pos[head], np.add(world.start, [0, 0, SNAKE18.module_diameter / 2]))
    assert model.geom_friction[model.geom("floor").id, 0] == world.friction
    again = mujoco.MjModel.from_xml_string(whole.to_xml())
    assert (again.nbody, again.ngeom, again.nu, again.nsensor, again.nexclude) == (
        model.nbody, model.ngeom, model.nu, model.nsensor, model.nexclude)
    assert np.allclose(again.body_pos, model.body_pos, atol=1e-6)
    with pytest.raises(ValueError, match="no 3-D model"):
        models.robot(dataclasses.replace(SNAKE18, name="eel7"))


def test_the_modules_report_the_torque_mujoco_applies():
    """Over the bus, settled in a static shape over the rock's edge, each module's reported
    torque is the actuator force MuJoCo applied, to the protocol's 1e-3 N m (plus what one
    1 ms substep of motion still changes)."""
    be = MujocoBackend(parse_world_3d("rock"))
    ctl = build("serpenoid", {"omega": 0.0})
    host, sim = pair(lambda end: SimulatedModules(end, "snake18", backend=be, mode="lockstep"))
    with ModuleGroup(host, range(1, 19), feedback_timeout=1.0) as group:
        group.discover(strict=True)
        group.enable()
        theta = ctl.reset()
        for _ in range(400):
            fb = group.cycle(theta)
            theta = ctl.step(Observation.of_torque(-fb.torque), 0.01)
        fb = group.cycle(theta)
    host.shutdown()
    applied = be.actuator_force()
    assert np.abs(applied).max() > 0.2  # the cantilevered front half loads the joints
    # the report samples the encoders at the SYNC, the force is from the last substep of the
    # period that follows: they may differ by k times what motor and output turned in it
    turned = (np.abs(be.joint_rates()) + np.abs(be.motors.omega_m)) * 0.01
    assert np.all(np.abs(fb.torque - applied) <= 1.5e-3 + SNAKE18.spring_k * turned)
    assert np.abs(fb.torque - applied).max() < 0.01


def test_rock_piles_are_seeded():
    a, b, c = parse_world_3d("rocks:4"), parse_world_3d("rocks:4"), parse_world_3d("rocks:5")
    assert a == b and a != c and len(a.rocks) == 80
    length = SNAKE18.n_modules * SNAKE18.module_length
    for rock in a.rocks:  # none cuts into the straight snake's lane at the start
        x, y, _ = rock.centre
        reach = math.hypot(rock.half[0], rock.half[1])
        assert not (x - reach < 0 and x + reach > -length and abs(y) < reach + 0.035)
    assert len(parse_world_3d("rocks:4:12").rocks) == 12
    for bad in ("rocks", "rocks:x", "rock:2", "rocks:1:0", "moon"):
        with pytest.raises(ValueError, match="world"):
            parse_world_3d(bad)


def test_the_daemon_drives_the_3d_snake_deterministically(tmp_path, capsys):
    runs = []
    for i in range(2):
        log = tmp_path / f"r{i}.mcap"
        assert main(["control", "--sim", "rocks:2", "--duration", "2", "--ramp", "0.5",
                     "--log", str(log), "--no-can-log", "--json"]) == 0
        runs.append(json.loads(capsys.readouterr().out.strip().splitlines()[-1]))
    assert runs[0]["path_length_m"] == runs[1]["path_length_m"] > 0
    assert runs[0]["loop"]["missing_feedback"] == 0
    assert runs[0]["cycles"] == 0  # 2 s after the ramp-in: under one wave period
    assert main(["control", "--sim", "rocks:2", "--robot", "hexapod12"]) == 2
    assert "snake18" in capsys.readouterr().err


def test_the_hexapod_model_and_its_rising_platform():
    from sim.world.robots import HEXAPOD12
    model = compile_model(HEXAPOD12)
    assert model.nu == 12 and model.nsensor == 48
    for leg in range(6):
        side = 1.0 if leg < 3 else -1.0  # legs 0-2 on the left
        for j in (2 * leg, 2 * leg + 1):  # proximal, distal: both pitch, foot-down positive
            jid = model.joint(f"hexapod12/j{j}").id
            assert np.allclose(model.jnt_axis[jid], [-side, 0, 0])
    # standing in eq. (19)'s shape, A = 0.5 on every leg, the stiff stance is level; the
    # platform under the left feet then rolls it towards the right
    stance = np.tile([0.5, -0.5], 6)
    be = MujocoBackend(parse_world_3d("platform:0.03:1"), HEXAPOD12, initial_joints=stance)
    from sim.module.signals import POSITION
    ones = np.ones(12)
    be.command(np.full(12, POSITION), stance, 0 * ones, 6 * ones, 7 * ones)
    for _ in range(100):
        be.step(0.01)
    assert abs(be.trunk_roll()) < math.radians(0.2)
    for _ in range(150):
        be.step(0.01)
    assert math.radians(3) < be.trunk_roll() < math.radians(8)
    with pytest.raises(ValueError, match="hexapod"):
        MujocoBackend(parse_world_3d("platform"))


def test_pictures_render_or_fall_back_to_a_projection(tmp_path, monkeypatch):
    from sim.physics.mujoco import render
    be = MujocoBackend(parse_world_3d("rock"))
    how = render.picture(be, tmp_path / "a.png", width=160, height=120)
    # MuJoCo's renderer where OpenGL works (PyOpenGL and EGL), the projection where not
    assert how == "mujoco offscreen" or how.startswith("matplotlib projection: ")
    assert (tmp_path / "a.png").stat().st_size > 0

    def no_gl(*args, **kwargs):
        raise ImportError("Failed to import OpenGL backend (MUJOCO_GL='egl')")

    monkeypatch.setattr(render.mujoco, "Renderer", no_gl)
    how = render.picture(be, tmp_path / "b.png")
    assert how == "matplotlib projection: Failed to import OpenGL backend (MUJOCO_GL='egl')"
    assert (tmp_path / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
