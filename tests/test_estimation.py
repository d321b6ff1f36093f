"""The host's estimate of where the body points (controller.estimation): rotations, the
kinematic chains against the simulated bodies, the virtual chassis's properties, the filter on
motions whose answer is known in closed form, and which IMUs it leaves out."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.estimation import ChassisEstimator, ImuHealth, chain, virtual_chassis
from controller.estimation import rotations as so3

N = 18
UP = np.array([0.0, 0.0, 9.81])
vectors = st.lists(st.floats(-2.5, 2.5), min_size=3, max_size=3).map(np.array)


@given(vectors)
@settings(max_examples=200, deadline=None)
def test_exp_and_log_invert_each_other_and_exp_is_a_rotation(v):
    r = so3.exp(v[None])[0]
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and np.linalg.det(r) == pytest.approx(1)
    assert np.allclose(so3.exp1(v), r, atol=1e-14)
    if np.linalg.norm(v) < math.pi - 1e-3:
        assert np.allclose(so3.log(r[None])[0], v, atol=1e-9)


@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_roll_pitch_yaw_round_trip(roll, pitch, yaw):
    angles = so3.euler_zyx(so3.from_euler_zyx(roll, pitch, yaw))
    assert angles == pytest.approx([roll, pitch, yaw], abs=1e-9)


def test_the_planar_chain_is_the_planar_worlds_body():
    """The planar world laid down bent: its module centres and frames, seen from its head
    module, are the chain's from the joint angles it reports."""
    from sim.physics.planar import PlanarBackend, free
    from sim.world.robots import SNAKE18
    bend = np.random.default_rng(3).uniform(-0.5, 0.5, 9)
    be = PlanarBackend(free(), SNAKE18, initial_joints=bend)
    joints = be.sense().output_angle
    rot, centres = chain("snake18-planar").frames(joints)
    world_rot = be.module_rotations()
    world = np.c_[be.module_positions(), np.zeros(N)]
    head_rot = world_rot[0]
    seen = (world - world[0]) @ head_rot  # in the head module's frame
    assert np.allclose(seen, centres - centres[0], atol=1e-9)
    assert np.allclose(np.einsum("ji,njk->nik", head_rot, world_rot), rot, atol=1e-12)


def test_the_3d_chain_is_the_mujoco_snakes_body():
    from sim.physics.mujoco.backend import MujocoBackend
    from sim.world.robots import SNAKE18
    q = np.random.default_rng(4).uniform(-0.6, 0.6, N)
    be = MujocoBackend(spec=SNAKE18, initial_joints=q)
    rot, centres = chain("snake18").frames(be.joint_angles())
    world_rot, world = be.module_rotations(), be.module_positions()
    base = world_rot[0] @ rot[0].T  # the root's frame in the world
    assert np.allclose(np.einsum("ij,njk->nik", base, rot), world_rot, atol=1e-9)
    assert np.allclose((world - world[0]) @ base, centres - centres[0], atol=1e-9)


@given(vectors, st.lists(st.floats(-1, 1), min_size=3, max_size=3).map(np.array),
       st.lists(st.floats(-0.8, 0.8), min_size=N, max_size=N).map(np.array))
@settings(max_examples=60, deadline=None)
def test_the_virtual_chassis_moves_with_the_body(turn, shift, joints):
    """Turn and move the whole body rigidly: the chassis turns and moves with it (the frame
    is the body's, whatever frame it is seen in)."""
    rot, centres = chain("snake18").frames(joints)
    r, o = virtual_chassis(rot, centres)
    g = so3.exp(turn[None])[0]
    r2, o2 = virtual_chassis(g @ rot, centres @ g.T + shift, previous_x=g @ r[:, 0])
    assert np.allclose(r2, g @ r, atol=1e-7) and np.allclose(o2, g @ o + shift, atol=1e-9)
    assert (centres[0] - o) @ r[:, 0] >= 0  # with no last axis, its x points to the head


def test_the_chassis_keeps_its_sign_as_the_body_curls():
    """A body that curls round until its head is behind its centroid: the chassis's x axis
    turns with it and never flips (a heading must not turn round in a cycle)."""
    ch = chain("snake18")
    x, xs = None, []
    for curl in np.linspace(0.0, 0.36, 200):
        q = np.zeros(N)
        q[0::2] = curl  # every yaw joint bent alike: an ever tighter arc, then a spiral
        rot, centres = ch.frames(q)
        r, _ = virtual_chassis(rot, centres, x)
        if x is not None:
            assert r[:, 0] @ x > 0.9
        x = r[:, 0]
        xs.append(x)
    # the last axis decides the sign, even against the head's side: nothing flips in a cycle
    r, _ = virtual_chassis(rot, centres, -x)
    assert r[:, 0] @ -x > 0.99
    r, _ = virtual_chassis(rot, centres)  # with none, the head's side does
    assert np.allclose(r[:, 0], x)


def test_the_chassis_of_a_straight_body_is_the_modules_frame():
    rot, centres = chain("snake18").frames(np.zeros(N))
    r, o = virtual_chassis(rot, centres)
    assert np.allclose(r, np.eye(3)) and o == pytest.approx([-9 * 0.0639, 0, 0])


RNG = np.random.default_rng(7)


def live(x: np.ndarray) -> np.ndarray:
    """x as a live part reads it: a live MEMS sensor never repeats its reading to the bit
    (ImuHealth takes a part that does for stuck); 1e-12 of noise, far below what is tested."""
    return x + RNG.normal(0, 1e-12, x.shape)


def _calibrated(est: ChassisEstimator, bias: np.ndarray, force=UP) -> None:
    for _ in range(100):
        est.calibrate(live(bias), live(np.tile(force, (N, 1))), np.ones(N, dtype=bool))
    est.start(np.zeros(N))


def test_a_body_turning_at_a_steady_rate_gives_that_yaw_and_the_bias_is_taken_out():
    """A straight snake spinning at 0.3 rad/s about the vertical, every gyro off by its own
    turn-on bias: after the still calibration, the yaw is 0.3 t exactly (to the rounding)."""
    rng = np.random.default_rng(0)
    bias = rng.uniform(-0.35, 0.35, (N, 3))
    est = ChassisEstimator(chain("snake18"))
    _calibrated(est, bias)
    w = np.zeros((N, 3))
    w[:, 2] = 0.3
    for k in range(1000):
        c = est.update(np.zeros(N), live(w + bias), live(np.tile(UP, (N, 1))), np.ones(N, bool),
                       0.01)
    assert c.yaw == pytest.approx(0.3 * 10.0, abs=1e-9) and c.yaw_rate == pytest.approx(0.3)
    assert abs(c.roll) < 1e-12 and abs(c.pitch) < 1e-12 and c.modules == N


def test_the_shapes_own_motion_is_not_a_turn():
    """The body bends its in-plane joints back and forth while its head frame stays still in
    the world: each module's gyro sees only its own joints' motion, and the chassis, which
    turns as the shape's principal axis does, comes back to where it started each period."""
    ch = chain("snake18-planar")
    est = ChassisEstimator(ch)
    _calibrated(est, np.zeros((N, 3)))
    dt, yaws = 0.01, []
    q_prev = np.zeros(N)
    rot_prev, _ = ch.frames(q_prev)
    for k in range(1, 401):
        q = np.zeros(N)
        q[0::2] = 0.4 * np.sin(2 * math.pi * k * dt + np.arange(9))
        rot, _ = ch.frames(q)
        # each module's mean rate over the period, in its own frame (about z: planar)
        w = np.zeros((N, 3))
        w[:, 2] = np.array([so3.log((rp.T @ r)[None])[0][2] for rp, r in zip(rot_prev, rot)]) / dt
        c = est.update(q, live(w), live(np.tile(UP, (N, 1))), np.ones(N, bool), dt)
        truth = so3.euler_zyx(virtual_chassis(rot, ch.frames(q)[1])[0])[2]
        yaws.append(c.yaw - truth)
        rot_prev = rot
    assert np.abs(yaws).max() < 1e-9


def test_the_tilt_comes_from_gravity_and_leaves_the_yaw():
    """Started level, a body whose accelerometers say it lies pitched by 0.1 rad converges to
    that pitch with the filter's time constant, and its yaw does not move."""
    est = ChassisEstimator(chain("snake18"), tilt_tau=1.0)
    _calibrated(est, np.zeros((N, 3)))
    tilted = so3.from_euler_zyx(0.0, 0.1, 0.0).T @ UP  # up, seen in the tilted frame
    for _ in range(1000):
        c = est.update(np.zeros(N), live(np.zeros((N, 3))), live(np.tile(tilted, (N, 1))),
                       np.ones(N, bool), 0.01)
    assert c.pitch == pytest.approx(0.1, abs=1e-4) and abs(c.yaw) < 1e-9 and abs(c.roll) < 1e-9


def test_a_failing_part_is_left_out_and_said():
    health = ImuHealth(4)
    g, a = np.zeros((4, 3)), np.tile(UP, (4, 1))
    rng = np.random.default_rng(1)
    news = []
    for k in range(30):
        gyro = g + rng.normal(0, 1e-3, (4, 3))
        gyro[1] = 0.123  # stuck: the same bits every sample
        fresh = np.array([True, True, k < 5, True])  # module 2 goes silent
        accel = a + rng.normal(0, 1e-2, (4, 3))
        accel[1] = a[1]  # module 1's whole part is stuck
        use = health.update(gyro, accel, fresh)
        news += health.news
    assert ("stuck", 1) in news and ("dead", 2) in news
    assert use.tolist() == [True, False, False, True]


def test_the_estimate_holds_when_modules_drop_out():
    """Two modules' IMUs stop (a dead part, a lost frame): the others carry the turn on."""
    est = ChassisEstimator(chain("snake18"))
    _calibrated(est, np.zeros((N, 3)))
    w = np.zeros((N, 3))
    w[:, 2] = -0.2
    fresh = np.ones(N, dtype=bool)
    for k in range(500):
        if k == 100:
            fresh[[3, 11]] = False
        c = est.update(np.zeros(N), live(w), live(np.tile(UP, (N, 1))), fresh, 0.01)
    assert c.yaw == pytest.approx(-1.0, abs=1e-9) and c.modules == N - 2
