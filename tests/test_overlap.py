"""The physics of a SYNC overlapping the host (sim/bus/overlap.py, sim/physics/worker.h): the same
bits as
the step taken in one piece, for the planar snake and the 3-D worlds, through the whole daemon;
and the wrapper's guard, that nothing reads the backend while a period runs."""

from __future__ import annotations

import numpy as np
import pytest

from controller.registry import build
from sim import worlds
from sim.physics.mujoco import substeps as mujoco_substeps
from sim.bus.overlap import Overlapped
from sim.physics.planar import substeps as planar_substeps
from sim.world.robots import ROBOTS
from sim.module.signals import POSITION
from tools.daemon.embedded import Embedded
from tools.daemon.session import Session, run_session

needs_planar = pytest.mark.skipif(not planar_substeps.compiled_available(),
                                  reason="the compiled planar substeps are not built here")
needs_mujoco = pytest.mark.skipif(not mujoco_substeps.compiled_available(),
                                  reason="the compiled MuJoCo substeps are not built here")


def _drive(backend, overlap: bool, periods: int) -> np.ndarray:
    """Sensors, centre of mass and module positions after each period, a wave commanded."""
    n = backend.n
    be = Overlapped(backend) if overlap else backend
    rows = []
    for k in range(periods):
        target = 0.6 * np.sin(0.7 * np.arange(n) - 0.02 * k)
        be.command(np.full(n, POSITION), target, np.zeros(n), np.full(n, 6.0), np.full(n, 5.0))
        if overlap:
            be.begin_step(0.01)
            assert be.time == pytest.approx(0.01 * (k + 1))  # read without waiting
        else:
            be.step(0.01)
        s = be.sense()
        rows.append(np.concatenate([s.output_angle, s.motor_angle, s.output_velocity,
                                    s.torque_saturated, be.centre_of_mass(),
                                    be.module_positions().ravel()]))
    return np.array(rows)


@needs_planar
def test_planar_overlapped_steps_give_the_same_bits():
    build_it = lambda: worlds.build("pegs:1", ROBOTS["snake18"])  # noqa: E731
    a, b = _drive(build_it(), False, 150), _drive(build_it(), True, 150)
    assert np.array_equal(a, b)
    assert np.ptp(a[:, :18], axis=0).max() > 0.3  # the snake moved


@needs_mujoco
@pytest.mark.parametrize("world,robot", [("rocks:1", "snake18"), ("platform", "hexapod12")])
def test_mujoco_overlapped_steps_give_the_same_bits(world, robot):
    build_it = lambda: worlds.build(world, ROBOTS[robot])  # noqa: E731
    a, b = _drive(build_it(), False, 60), _drive(build_it(), True, 60)
    assert np.array_equal(a, b)


@needs_planar
def test_the_wrapper_waits_before_anything_reads_the_world():
    backend = worlds.build("pegs:1", ROBOTS["snake18"])
    be = Overlapped(backend)
    be.step(0.01)  # the world's first step is checked, the numpy way
    be.begin_step(0.01)
    assert backend._compiled.running  # the period is out in the worker's thread
    assert len(be.path) == 3  # reading the ground truth finished it first
    assert not backend._compiled.running
    be.begin_step(0.01)
    be.step(0.01)  # a whole step after a begun one: both, in order
    assert len(be.path) == 5 and be.time == pytest.approx(0.04)


@needs_planar
def test_the_worker_refuses_out_of_order_calls():
    worker = planar_substeps._substeps.Worker()
    assert not worker.busy
    with pytest.raises(RuntimeError, match="no period is running"):
        worker.wait()
    with pytest.raises(TypeError):
        planar_substeps._substeps.Worker(1)
    with pytest.raises(TypeError):
        worker.start(1, 2)  # bad arguments: nothing started
    assert not worker.busy
    del worker  # its thread ends


@needs_planar
def test_a_daemon_run_with_overlap_logs_what_one_without_does(tmp_path):
    """The whole stack, lockstep, on the peg board: the overlapped run's joints, shape and
    world topics are the same as the run's that steps in one piece."""
    from tools.logs.reader import read_messages

    def run(overlap: bool) -> dict:
        log = tmp_path / f"{overlap}.mcap"
        summary = run_session(Session(build("three-windows"),
                                      sim=Embedded("pegs:1", overlap=overlap),
                                      duration=3.0, log=str(log)))
        assert summary["ok"], summary
        topics = {}
        for topic, t, msg in read_messages(log, {"/joints", "/shape", "/world"}):
            if topic in ("/joints", "/shape", "/world"):
                topics.setdefault(topic, []).append((t, msg))
        return summary, topics

    (sa, a), (sb, b) = run(False), run(True)
    assert a == b and len(a["/joints"]) > 250
    assert sa["displacement_m"] == sb["displacement_m"]
