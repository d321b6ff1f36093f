"""The planar snake's substep loop: compiled (sim/physics/planar/_substeps.c) and numpy give the
same
bits, over a run that goes through every branch of the motor model (free servo, speed limit,
torque limit, back-drive, limp) among pegs, and with pushes (which go the numpy way)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.physics.planar import PlanarBackend, Push, lattice, random_board
from sim.physics.planar import substeps
from sim.module.signals import LIMP, POSITION

N = 18


def _run(compiled: bool, seconds: float, pushes=()) -> np.ndarray:
    """Everything a period leaves behind, a row per 10 ms period: the modules' sensors, the
    springs' rest angles, the pegs' forces and torques, the contacts, the centre of mass and
    the modules' positions. Not compiled: nothing compiled at all (SEA_SIM_NUMPY)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SEA_SIM_NUMPY", "0" if compiled else "1")
        be = PlanarBackend(lattice(0.15, "hex"))
    assert (be._compiled is not None) == compiled
    for p in pushes:
        be.add_push(p)
    rows = []
    for k in range(int(round(seconds / 0.01))):
        t = k * 0.01
        mode = np.full(N, POSITION)
        if 3.0 <= t < 3.5:
            mode[[4, 9]] = LIMP  # limp modules follow their outputs
        target = 0.9 * np.sin(0.7 * np.arange(N) - 2.0 * t) * min(1.0, t / 2)
        torque_limit = np.full(N, 7.0 if t < 6 else 1.5)  # late: stalls and back-drive
        be.command(mode, target, np.zeros(N), np.full(N, 6.0 if t < 4 else 1.0), torque_limit)
        be.step(0.01)
        s, m = be.sense(), be.last
        rows.append(np.concatenate([
            s.output_angle, s.motor_angle, s.output_velocity, s.motor_velocity,
            s.torque_saturated, s.motor_temperature, be.world.rest, m.contact_force.ravel(),
            m.external_torque, [m.peg_contacts], be.centre_of_mass(),
            be.module_positions().ravel()]))
    return np.array(rows)


needs_compiled = pytest.mark.skipif(not substeps.compiled_available(),
                                    reason="the compiled substep loop is not built here")


def test_the_compiled_loop_is_built():
    """setup.py builds it wherever a C compiler is (as in CI); without it the numpy loop runs,
    slower, so an install that silently lost it should not pass unnoticed."""
    assert substeps._substeps is not None, (
        "sim/physics/planar/_substeps.c was not compiled: pip install -e . needs a C compiler "
        "(the numpy loop still runs, about four times slower)")


@needs_compiled
def test_compiled_and_numpy_substeps_give_the_same_bits():
    a, b = _run(False, 10.0), _run(True, 10.0)
    assert a[:, -39].sum() > 500  # the pegs were touched: the contact sums were exercised
    sat = slice(4 * N, 5 * N)
    assert a[:, sat].any() and not a[:, sat].all()  # the torque limit bit, and let go
    assert np.array_equal(a, b), np.abs(a - b).max()


@needs_compiled
def test_a_pushed_period_goes_the_numpy_way_with_the_same_result():
    pushes = [Push(link=4, force=(0.0, 2.0), start=1.005, end=1.5),
              Push(link=0, force=(1.0, 0.0), start=2.0, end=2.2, frame="link")]
    a, b = _run(False, 3.0, pushes), _run(True, 3.0, pushes)
    assert np.array_equal(a, b)
    be = PlanarBackend(random_board(1))
    be.step(0.01)  # the first step is pymunk's checked one, which the numpy loop takes
    be.add_push(pushes[0])
    be.world.time = 0.995  # a push that starts within the next period
    assert not be._compiled.takes(0.01)
    be.world.time = 1.6
    assert be._compiled.takes(0.01)


@needs_compiled
def test_the_numpy_loop_can_be_chosen(monkeypatch):
    monkeypatch.setenv("SEA_SIM_NUMPY", "1")
    assert not substeps.compiled_available()
    assert PlanarBackend(random_board(1))._compiled is None


@needs_compiled
def test_bad_buffers_are_refused_not_read_past():
    be = PlanarBackend(random_board(1))
    be.step(0.01)  # the first, checked step
    run = be._compiled
    m = be.motors
    def period(theta_m, state):
        return (run._space, run._springs, run._links, 10, 0.001, 200.0, False, True,
                np.zeros(N), theta_m, m._sat, np.zeros((10, 3)), np.zeros(9), state, m.target,
                m.velocity_ff, m.speed_limit, m._reach, m._limp)

    for args, what in ((period(np.zeros(N - 1), np.zeros(20)), "theta_m"),
                       (period(np.zeros(N), np.zeros(19)), "state")):
        with pytest.raises(ValueError, match=what):
            substeps._substeps.period(*args)
        worker = substeps._substeps.Worker()
        with pytest.raises(ValueError, match=what):
            worker.start(*args)
        assert not worker.busy
