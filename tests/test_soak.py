"""The soak's short variant (bench/soak.py runs the hour): a minute of simulated time with 1 %
frame loss and a reboot every 20 s, checked by tools.experiments.soak's accounting."""

from __future__ import annotations

import pytest

from tools.experiments.soak import reboot_plan, soak


@pytest.mark.slow
def test_a_minute_of_soak_with_loss_and_reboots_is_fully_accounted_for(tmp_path):
    report = soak(60.0, loss=0.01, reboot_every=20.0, out=tmp_path, seed=3)
    assert report.problems == []
    f = report.figures()
    assert f["sessions"] == 3 and f["reboots"] == 2 and f["safe_stops"] == 2
    assert f["false_safe_stops"] == 0
    # about 1 % of 18 feedbacks a cycle were lost, and the host missed exactly those
    assert 0.007 < f["missing_feedback"] / (18 * f["cycles"]) < 0.013
    assert f["missing_feedback"] == f["frames_lost"]["FEEDBACK"]


def test_the_soak_calls_a_stop_that_no_reboot_explains_a_false_one(tmp_path):
    """The accounting can fail: at 30 % loss the daemon cannot configure the modules (three
    attempts a register) or loses one within seconds, and the soak reports a false stop
    instead of carrying on."""
    report = soak(30.0, loss=0.3, reboot_every=100.0, out=tmp_path, seed=3)
    assert not report.ok
    assert any("false safe stop" in p for p in report.problems)
    assert report.figures()["false_safe_stops"] == 1
    assert report.simulated_s < 30.0


def test_reboots_walk_down_the_body():
    assert reboot_plan(3600, 600, 18) == [(600, 3), (1200, 8), (1800, 13), (2400, 18),
                                          (3000, 5)]
    with pytest.raises(ValueError, match="must be positive"):
        reboot_plan(10, 0, 18)
