"""The 3-D backend's substep loop: compiled (sim/physics/mujoco/_substeps.c) and numpy give the
same
bits, for the snake on a rock pile and for the hexapod on its rising platform, through the
motor model's branches (free servo, speed and torque limits, back-drive, limp)."""

from __future__ import annotations

import numpy as np
import pytest

from sim import worlds
from sim.physics.mujoco import substeps
from sim.world.robots import HEXAPOD12, SNAKE18
from sim.module.signals import LIMP, POSITION


def _run(compiled: bool, world: str, robot, seconds: float) -> np.ndarray:
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SEA_SIM_NUMPY", "0" if compiled else "1")
        be = worlds.build(world, robot)
    assert (be._compiled is not None) == compiled
    n, rows = robot.n_modules, []
    for k in range(int(round(seconds / 0.01))):
        t = k * 0.01
        mode = np.full(n, POSITION)
        if 1.0 <= t < 1.3:
            mode[[2, 7]] = LIMP
        target = 0.7 * np.sin(0.6 * np.arange(n) - 3.0 * t) * min(1.0, t / 0.5)
        limit = np.full(n, 7.0 if t < 1.5 else 1.0)  # late: stalls and back-drive
        be.command(mode, target, np.zeros(n), np.full(n, 6.0 if t < 0.8 else 1.5), limit)
        be.step(0.01)
        s = be.sense()
        rows.append(np.concatenate([
            s.output_angle, s.motor_angle, s.output_velocity, s.motor_velocity,
            s.torque_saturated, s.motor_temperature, be.actuator_force(),
            be.centre_of_mass(), be.module_positions().ravel(), be.data.qpos, be.data.qvel]))
    return np.array(rows)


needs_compiled = pytest.mark.skipif(not substeps.compiled_available(),
                                    reason="the compiled 3-D substep loop is not built here")


def test_the_compiled_loop_is_built():
    assert substeps._substeps is not None, (
        "sim/physics/mujoco/_substeps.c was not compiled: pip install -e . needs a C compiler")
    assert substeps.compiled_available(), "mj_step was not found in MuJoCo's library"


@needs_compiled
@pytest.mark.parametrize("world, robot", [("rocks:1", SNAKE18), ("platform:0.03:0.5", HEXAPOD12)])
def test_compiled_and_numpy_substeps_give_the_same_bits(world, robot):
    a, b = _run(False, world, robot, 2.0), _run(True, world, robot, 2.0)
    n = robot.n_modules
    sat = a[:, 4 * n:5 * n]
    assert sat.any() and not sat.all()
    if world.startswith("platform"):  # the slab rose under the feet (0.5 s to 1 s)
        assert worlds.build(world, robot)._platform.z(1.2) > 0.02
    assert np.array_equal(a, b), np.abs(a - b).max()
