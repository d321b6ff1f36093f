"""The progress metric (sim.world.progress): the body's own oscillation is not travel, a snake that
goes nowhere scores as stalled, and one that moves straight scores its true distance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.registry import build
from sim.world.progress import STALL_FRACTION, describe, measure, wave_period
from tools.daemon.session import Session, run_session

P = 2 * math.pi  # omega = 1
BODY = 1.15


def oscillating(t, drift=(0.0, 0.0)):
    """A centre of mass that loops within every period (two harmonics, as an undulating body's
    does) on top of a steady drift (m/s)."""
    x = drift[0] * t + 0.03 * np.sin(2 * t + 0.3) + 0.01 * np.cos(3 * t)
    y = drift[1] * t + 0.05 * np.sin(t)
    return np.stack([x, y], 1)


def test_oscillation_within_a_period_is_not_distance():
    t = np.arange(0, 60.0, 0.01)
    p = measure(t, oscillating(t), P, start=2.0, body_length=BODY)
    assert p.cycles == 9 and p.distance_m < 1e-3 and p.path_length_m > 2.0
    assert p.stalled and p.stalled_periods == 9 and p.stalled_fraction == 1.0
    assert p.cycles_per_m > 1e3  # thrashing in place scores badly, never well


def test_straight_drift_scores_its_true_distance():
    t = np.arange(0, 60.0, 0.01)
    v = np.array([0.006, -0.002])  # m/s
    p = measure(t, oscillating(t, v), P, start=2.0, body_length=BODY)
    true = np.linalg.norm(v) * p.cycles * P
    assert p.distance_m == pytest.approx(true, rel=1e-6)
    assert p.progress_m == pytest.approx(v[0] * p.cycles * P, rel=1e-6)
    assert p.cycles_per_m == pytest.approx(p.cycles / true, rel=1e-6)
    assert not p.stalled and p.stalled_periods == 0


def test_backwards_is_not_a_stall_and_direction_sets_progress():
    t = np.arange(0, 40.0, 0.01)
    p = measure(t, oscillating(t, (-0.01, 0.0)), P, body_length=BODY)
    assert p.progress_m < 0 and not p.stalled and p.distance_m == pytest.approx(-p.progress_m)
    q = measure(t, oscillating(t, (-0.01, 0.0)), P, body_length=BODY, direction=(-2.0, 0.0))
    assert q.progress_m == pytest.approx(-p.progress_m)


def test_only_whole_periods_count_and_the_stall_threshold_is_stated():
    t = np.arange(0, 2.5 * P, 0.01)
    assert measure(t, oscillating(t), P, body_length=BODY).cycles == 2
    short = measure(t[:300], oscillating(t[:300]), P, body_length=BODY)
    assert short.cycles == 0 and short.distance_m is None and short.cycles_per_m is None
    assert not short.stalled and short.path_length_m > 0
    # just under and just over the stall threshold over the last three periods
    edge = STALL_FRACTION * BODY / P
    t = np.arange(0, 40.0, 0.01)
    assert measure(t, oscillating(t, (0.9 * edge, 0)), P, body_length=BODY).stalled
    assert not measure(t, oscillating(t, (1.1 * edge, 0)), P, body_length=BODY).stalled


def test_the_line_for_people_says_stalled_and_short():
    t = np.arange(0, 40.0, 0.01)
    stalled = describe(measure(t, oscillating(t), P, body_length=BODY).as_dict())
    assert "STALLED" in stalled and "over 6 cycles" in stalled
    moving = describe(measure(t, oscillating(t, (0.01, 0)), P, body_length=BODY).as_dict())
    assert "STALLED" not in moving and "progress +0.377 m" in moving
    short = describe(measure(t[:300], oscillating(t[:300]), P, body_length=BODY).as_dict())
    assert short.startswith("progress: not one whole wave period")


def test_bad_input_is_refused():
    t = np.arange(0, 10.0, 0.1)
    with pytest.raises(ValueError, match="period"):
        measure(t, np.zeros((len(t), 2)), 0.0, body_length=BODY)
    with pytest.raises(ValueError, match="one time per sample"):
        measure(t, np.zeros((3, 2)), P, body_length=BODY)
    assert wave_period(0.0) is None and wave_period(-2.0) == pytest.approx(math.pi)


def daemon(world: str, seconds: float) -> dict:
    s = run_session(Session(build("serpenoid"), sim=world, duration=seconds, ramp=2.0))
    assert s["exit"] == 0, s["reason"]
    return s


@pytest.mark.slow
def test_the_open_loop_snake_held_among_pegs_scores_as_stalled():
    """lattice:0.3 holds the open-loop gait undulating between two rows of pegs."""
    s = daemon("lattice:0.3", 40.0)
    assert s["cycles"] == 6 and s["stalled"] and s["stalled_periods"] >= 5
    assert abs(s["progress_m"]) < 0.05 and s["cycles_per_m"] > 100
    assert s["path_length_m"] > 20 * s["distance_m"]  # what the old metric counted


@pytest.mark.slow
def test_a_snake_drifting_straight_scores_its_true_distance():
    """On the free floor the open-loop gait drifts tail first along a straight line, so the
    period-sampled arc length must equal the net displacement, within 2 %."""
    s = daemon("free", 40.0)
    net = float(np.hypot(*s["displacement_m"]))
    assert s["distance_m"] == pytest.approx(net, rel=0.02)
    assert s["progress_m"] < -0.2 and not s["stalled"]
    assert s["path_length_m"] > 1.5 * net  # the old arc length was far off
