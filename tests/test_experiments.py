"""The paper's experiments (`sea experiment`): their parts, and short runs end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from controller.registry import build
from sim.physics.planar import PlanarBackend
from sim.physics.planar.chain import links
from sim.world.pegs import free
from sim.physics.planar.push import Push
from tools.cli import main
from tools.daemon.session import Hooks, Session, run_session
from tools.experiments import calibrate, fig10
from tools.experiments.body import crest_push, lateral_offsets, link_of_arc
from tools.experiments.stats import mean_sd, paired_permutation


def test_paired_permutation_exact_values():
    # five pairs, every difference negative: only the all-minus and all-plus patterns are as
    # extreme, 2 of 32
    mean, p = paired_permutation([1, 2, 3, 4, 5], [2, 3, 4, 5, 6])
    assert mean == -1.0 and p == pytest.approx(2 / 32)
    # differences +1, -1 cancel: every pattern is at least as extreme as a mean of 0
    assert paired_permutation([1, 2], [2, 1]) == (0.0, 1.0)
    assert mean_sd([1.0, 3.0]) == (2.0, pytest.approx(math.sqrt(2)))
    assert mean_sd([4.0]) == (4.0, 0.0)
    with pytest.raises(ValueError):
        paired_permutation([], [])


def test_the_chain_is_the_simulators_body():
    """sim.physics.planar.chain, which places the presses, matches the pymunk world posed the same
    way."""
    theta = build("three-windows", {"omega": 0.0}).reset(0.0)[0::2]
    be = PlanarBackend(free(), initial_joints=theta)
    assert np.allclose(be.world.joint_angles(), theta, atol=1e-12)
    sim = be.world.link_positions()
    ours, angles = links(theta)
    # the same shape up to where the head lies: head at the origin along +x in ours
    head, a0 = sim[0], be.world.link_angles()[0]
    rot = np.array([[math.cos(a0), -math.sin(a0)], [math.sin(a0), math.cos(a0)]])
    assert np.allclose(head + ours @ rot.T, sim, atol=1e-9)
    # laid down, the springs are at rest: no torque before anything moves
    assert np.allclose(be.spring_torque(), 0.0)


def test_a_crest_press_points_at_the_axis_and_turns_with_the_link():
    theta = build("three-windows", {"omega": 0.0}).reset(0.0)[0::2]
    offset, normal, angles = lateral_offsets(theta)
    push = crest_push(theta, link_of_arc(math.pi, theta.size), 4.0, 1.0, 2.0)
    assert abs(offset[push.link]) == np.abs(offset[push.link - 1:push.link + 2]).max()
    c, s = math.cos(angles[push.link]), math.sin(angles[push.link])
    world = np.array([c * push.force[0] - s * push.force[1], s * push.force[0] + c * push.force[1]])
    assert np.linalg.norm(world) == pytest.approx(4.0)
    assert np.sign(world @ normal) == -np.sign(offset[push.link])  # towards the axis
    assert [link_of_arc(m, 9) for m in (math.pi / 3, math.pi, 5 * math.pi / 3)] == [2, 5, 8]


def test_a_link_frame_push_follows_the_link():
    """On a frictionless floor a push of (0, F) in a link's frame accelerates that link along
    its own left normal, however the link lies."""
    be = PlanarBackend(free(), initial_joints=np.full(9, 0.3), ground_friction=0.0)
    link = 4
    angle = be.world.link_angles()[link]
    be.world.add_push(Push(link, (0.0, 2.0), 0.0, 1.0, frame="link"))
    before = be.world.link_positions()[link]
    be.step(0.01)
    moved = be.world.link_positions()[link] - before
    left = np.array([-math.sin(angle), math.cos(angle)])
    assert moved @ left > 0.9 * np.linalg.norm(moved) > 0
    with pytest.raises(ValueError, match="frame"):
        Push(0, (0.0, 1.0), 0.0, 1.0, frame="body")


def test_a_sessions_end_condition_stops_the_run_and_the_metric():
    seen = []

    def after_eight_seconds(backend):
        seen.append(backend)
        return "enough" if backend.time >= 8.0 else None

    # no IMU frames: no still second before the run, so the world's clock is the run's
    summary = run_session(Session(build("three-windows"), sim="pegs:3", duration=20, ramp=0.5,
                                  imu_divider=0), hooks=Hooks(until=after_eight_seconds))
    assert summary["exit"] == 0 and summary["reason"] == "enough"
    assert 8.0 <= summary["control_time_s"] <= 8.2
    # one whole wave period fits between the ramp-in's end (0.5 s) and the end of control
    assert summary["cycles"] == 1 and summary["measured_from_s"] == 0.5
    # the ramp-out after the end is not in the metric: the whole path is longer
    whole = seen[-1].progress(2 * math.pi, 0.5)
    assert whole.path_length_m > summary["path_length_m"] > 0


def test_fig2_whole_body_compliance(tmp_path, capsys):
    """A_d gives way under the press and comes back (the issue's checks, computed from the
    daemon's own log)."""
    assert main(["experiment", "fig2", "--out", str(tmp_path), "--json", "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] and len(report["checks"]) == 2
    for f in ("fig2.png", "fig2.json", "fig2.csv", "fig2.mcap"):
        assert (tmp_path / "fig2" / f).stat().st_size > 0
    rows = (tmp_path / "fig2" / "fig2.csv").read_text().splitlines()
    assert rows[0].startswith("t,sigma_d[kappa],sigma_d[A1]") and len(rows) > 900


@pytest.mark.slow
def test_fig5_windows_answer_where_pressed(tmp_path, capsys):
    main(["experiment", "fig5", "--out", str(tmp_path), "--json", "--no-progress"])
    checks = {c["check"]: c["passed"] for c in json.loads(capsys.readouterr().out)["checks"]}
    assert len(checks) == 7
    # what holds in this simulator (docs/experiments.md says why the back window does not)
    for text, passed in checks.items():
        if text.startswith(("A_1 falls", "A_2 falls", "A_3, untouched", "all return")):
            assert passed, text
    assert (tmp_path / "fig5" / "fig5.png").stat().st_size > 0


@pytest.mark.slow
def test_fig10_short_variant_runs_every_controller(tmp_path, capsys):
    """CI's short fig10: one board and the free floor, trials of one wave period after the
    ramp-in, on a pool of two processes."""
    assert main(["experiment", "fig10", "--trials", "1", "--time", "9", "--jobs", "2",
                 "--seed", "7", "--out", str(tmp_path), "--json", "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    names = ["serpenoid", "cpg", "cpg-force", "single-amplitude", "three-windows",
             "six-windows", "nine-windows"]
    assert list(report["table"]) == names
    doc = json.loads((tmp_path / "fig10" / "fig10.json").read_text())
    assert sorted((t["controller"], t["world"]) for t in doc["trials"]) == sorted(
        [(c, "pegs:7") for c in names] + [(c, "free") for c in names])
    for trial in doc["trials"]:
        assert trial["time_s"] == pytest.approx(9.0) and trial["cycles"] == 1
        assert trial["outcome"] in fig10.OUTCOMES
        assert trial["cycles_per_m"] == pytest.approx(1 / trial["distance_m"])
        assert trial["progress_per_cycle_m"] == trial["progress_m"]
        assert abs(trial["progress_m"]) <= trial["distance_m"] + 1e-12
        assert 0 < trial["peak_torque_nm"] <= 7.0 and 0 <= trial["time_at_torque_limit"] <= 1
    for c, row in report["table"].items():
        free_trial = next(t for t in doc["trials"] if t["controller"] == c and t["seed"] is None)
        assert row["drift_per_cycle_m"] == free_trial["progress_per_cycle_m"]
        assert sum(row["outcomes"].values()) == 1
    offsets = calibrate.load_offsets()
    by = {t["controller"]: t for t in doc["trials"] if t["seed"] == 7}
    assert by["nine-windows"]["constants"] == {"friction_offset": offsets["nine-windows"]}
    assert by["cpg"]["constants"] == {}
    assert len((tmp_path / "fig10" / "fig10.csv").read_text().splitlines()) == 15
    assert (tmp_path / "fig10" / "fig10.png").stat().st_size > 0
    assert doc["physics"] == "planar" and {t["physics"] for t in doc["trials"]} == {"planar"}
    # the picture: each mean a bar of its own colour, in the legend, behind the trials' bars
    from matplotlib.colors import same_color, to_rgb
    fig = fig10.figure(doc["table"])
    top = fig.axes[0]
    assert "mean, sd" in [t.get_text() for t in top.get_legend().get_texts()]

    def coloured(colour):  # by hue, whatever the alpha
        return [c for c in top.collections if same_color(to_rgb(c.get_color()[0]), colour)]
    means = [c for c in coloured(fig10.MEAN) if c.get_linewidth()[0] == 5]
    trials = [c for colour in fig10.COLOURS.values() for c in coloured(colour)]
    assert len(means) == len(names) and len(trials) == len(names)  # one trial each
    assert not any(same_color(fig10.MEAN, colour) for colour in fig10.COLOURS.values())
    assert all(c.get_zorder() > m.get_zorder() for c in trials for m in means)


@pytest.mark.slow
def test_fig10_runs_the_boards_3d_twins_and_records_the_engine(tmp_path, capsys):
    assert main(["experiment", "fig10", "--physics", "mujoco", "--contact-time", "0.004",
                 "--trials", "1", "--time", "9", "--controllers", "serpenoid", "--seed", "7",
                 "--out", str(tmp_path), "--json", "--no-progress"]) == 0
    doc = json.loads((tmp_path / "fig10-3d-contact0.004" / "fig10.json").read_text())
    assert doc["physics"] == "mujoco" and doc["contact_time_s"] == 0.004
    assert sorted(t["world"] for t in doc["trials"]) == ["free3d", "pegs3d:7"]
    assert {(t["physics"], t["contact_time_s"]) for t in doc["trials"]} == {("mujoco", 0.004)}
    rows = (tmp_path / "fig10-3d-contact0.004" / "fig10.csv").read_text().splitlines()
    assert rows[0].startswith("controller,seed,world,physics,") and ",pegs3d:7,mujoco," in rows[1]


@pytest.mark.slow
def test_calibration_measures_an_offset_and_checks_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(calibrate, "CONTROLLERS", ("single-amplitude",))
    monkeypatch.setattr(calibrate, "OFFSETS", tmp_path / "offsets.json")
    with pytest.raises(ValueError, match="sea experiment calibrate"):
        calibrate.load_offsets()
    assert main(["experiment", "calibrate", "--cycles", "1", "--write", "--out", str(tmp_path),
                 "--json", "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    (run,) = report["runs"]
    assert math.isfinite(run["friction_offset"])
    # single-amplitude's parameters are (kappa, A), A alone compliant: the offset is A's mean
    assert run["friction_offset"] == pytest.approx(run["per_parameter_mean"][1], abs=1e-6)
    assert abs(run["mean_sigma_deviation_with_offset"]) < 0.05
    assert calibrate.load_offsets() == {"single-amplitude": round(run["friction_offset"], 6)}


def test_bad_experiment_options_exit_2(tmp_path, capsys):
    assert main(["experiment", "fig11", "--out", str(tmp_path)]) == 2
    assert "valid: fig2, fig5, fig10, calibrate" in capsys.readouterr().err
    assert main(["experiment", "fig2", "--trials", "3", "--out", str(tmp_path)]) == 2
    assert "--trials is for fig10" in capsys.readouterr().err
    assert main(["experiment", "fig10", "--jobs", "0", "--out", str(tmp_path)]) == 2
    assert main(["experiment", "fig10", "--time", "1", "--out", str(tmp_path)]) == 2
    assert "--time" in capsys.readouterr().err
    assert main(["experiment", "fig10", "--contact-time", "0.001", "--out", str(tmp_path)]) == 2
    assert "--contact-time is for --physics mujoco" in capsys.readouterr().err
    assert main(["experiment", "fig7", "--physics", "mujoco", "--out", str(tmp_path)]) == 2
    assert "--physics is for fig10" in capsys.readouterr().err


def test_a_failing_trial_is_exit_1_not_a_usage_error(tmp_path, capsys, monkeypatch):
    """Whatever a trial raises inside (here a ValueError from a missing log), the command
    reports the trial and exits 1; exit 2 stays for bad options."""
    from tools.experiments import session

    def broken(log):
        raise ValueError(f"{log}: no /shape messages")

    monkeypatch.setattr(session, "shape_series", broken)
    monkeypatch.setattr("tools.experiments.pressing.shape_series", broken)
    assert main(["experiment", "fig2", "--out", str(tmp_path), "--no-progress"]) == 1
    assert "1 of 1 trials failed: fig2 fig2: ValueError: " in capsys.readouterr().err


@pytest.mark.slow
def test_fig9_short_variant_levels_the_hexapod(tmp_path, capsys):
    """The hexapod on its rising platform, through the daemon, in a short run: the roll
    anti-compliance leans against the platform; the per-leg form shares its load unevenly."""
    main(["experiment", "fig9", "--time", "6", "--jobs", "2", "--out", str(tmp_path),
          "--json", "--no-progress"])
    report = json.loads(capsys.readouterr().out)
    roll = report["settled_roll_deg"]
    assert 2.0 < roll["stiff"] < 8.0  # the left side up: positive roll
    assert 0.0 < roll["level"] < 0.8 * roll["stiff"]
    assert report["per_leg_largest_sigma_change"] > 0.05
    doc = json.loads((tmp_path / "fig9" / "fig9.json").read_text())
    level = next(r for r in doc["runs"] if r["run"] == "level")
    assert level["constants"]["gravity"][0] < 0 and len(level["constants"]["gravity"]) == 2
    assert (tmp_path / "fig9" / "fig9.png").stat().st_size > 0


@pytest.mark.slow
def test_fig6_and_fig7_short_variants_run_on_the_3d_snake(tmp_path, capsys):
    assert main(["experiment", "fig6", "--time", "3", "--jobs", "2", "--out", str(tmp_path),
                 "--json", "--no-progress"]) == 0
    fig6 = json.loads(capsys.readouterr().out)
    held = fig6["settled"]["held"]["settled_sigma"]
    assert all(held[f"phi{k}"] == 0.0 for k in (1, 2, 3))  # held: no twist
    assert fig6["settled"]["compliant"]["modules_on_the_rock"] >= 1  # lying on the rock
    assert main(["experiment", "fig7", "--trials", "1", "--time", "4", "--jobs", "2",
                 "--out", str(tmp_path), "--json", "--no-progress"]) == 0
    fig7 = json.loads(capsys.readouterr().out)
    assert list(fig7["table"]) == ["torsional-windows", "torsional-held", "serpenoid"]
    rows = (tmp_path / "fig7" / "fig7.csv").read_text().splitlines()
    assert len(rows) == 4 and all(",2000," in r for r in rows[1:])
    assert rows[0].endswith("heading_change_deg,lateral_turned_m,lateral_slipped_m")
    # 3 s of control is less than one heading window (two periods of 6.3 s): no walk to pool
    walk = fig7["table"]["serpenoid"]["heading"]
    assert walk["diffusion_deg2_per_m"] is None and walk["chance_within"] is None
    assert walk["end_to_end_deg2_per_m"] is None
    assert 0 < walk["diffusion_for_4_of_5"] and 1.5 < walk["pile_length_m"] < 3
    for f in ("fig6/fig6.png", "fig7/fig7.png", "fig7/logs/torsional-windows-seed2000.png"):
        assert (tmp_path / f).stat().st_size > 0


def test_fig10_takes_constants_per_controller_and_names_a_bad_table(tmp_path):
    from types import SimpleNamespace
    good = tmp_path / "c.toml"
    good.write_text("[serpenoid]\neta = 1.0\n[nine-windows]\neta = 1.0\n")
    opts = SimpleNamespace(time=None, seed=7000, trials=1, out=str(tmp_path),
                           controllers="serpenoid,obstacle-aided", constants=str(good))
    params = {t.key: t.params for t in fig10.trials(opts)}
    assert params["serpenoid/seed7000"]["constants"] == {"eta": 1.0}
    assert params["obstacle-aided/seed7000"]["constants"] == {}  # unused table: ignored
    bad = tmp_path / "bad.toml"
    bad.write_text("[serpenoid]\netaa = 1.0\n")
    with pytest.raises(ValueError, match=r"bad.toml: \[serpenoid\]: unknown key 'etaa'"):
        fig10.trials(SimpleNamespace(**{**vars(opts), "constants": str(bad)}))


def test_fig7_takes_constants_over_its_own_runs(tmp_path, capsys):
    from types import SimpleNamespace
    from tools.experiments import fig7
    good = tmp_path / "c.toml"
    good.write_text("[sidewinding]\nomega = 2.5\n[torsional-windows]\neta = 1.2\n")
    opts = SimpleNamespace(time=None, seed=2200, trials=1, out=str(tmp_path),
                           controllers="sidewinding,torsional-windows,serpenoid",
                           constants=str(good))
    params = {t.key: t.params for t in fig7.trials(opts)}
    assert params["sidewinding/seed2200"]["constants"] == {"omega": 2.5}
    assert params["torsional-windows/seed2200"]["constants"] == {"eta": 1.2}
    assert params["serpenoid/seed2200"]["constants"] == {}
    bad = tmp_path / "bad.toml"
    bad.write_text("[sidewinding]\nlift = -\n")
    with pytest.raises(ValueError, match=r"bad.toml"):
        fig7.trials(SimpleNamespace(**{**vars(opts), "constants": str(bad)}))
    assert main(["experiment", "fig7", "--constants", str(bad), "--trials", "1",
                 "--out", str(tmp_path), "--no-progress"]) == 2  # the command line takes it
    assert "bad.toml" in capsys.readouterr().err


def test_a_trials_end_says_where_the_front_half_left_the_pegs():
    assert fig10.exit_of(f"{fig10.THROUGH} past the far side") == "far"
    assert fig10.exit_of(f"{fig10.THROUGH} past a side") == "side"
    assert fig10.exit_of(fig10.BACKED_OUT) is None
    assert fig10.outcome(f"{fig10.THROUGH} past a side", stalled=False) == "through"


def test_a_pile_trial_ends_over_only_past_the_far_edge_between_its_sides():
    """Sidewinding on open ground runs in wide circles: a snake that left a pile by a side and
    came round outside the rocks to beyond the far edge has not crossed it (seen in the first
    judging run's pictures, docs/experiments.md)."""
    from types import SimpleNamespace
    from tools.experiments import fig7
    ended = fig7.pile_exit((-2.0, 1.6, -0.7, 0.7))

    def at(x, y):  # the front half lying along x from (x, y), the back half behind it
        xs = np.r_[x + 0.06 * np.arange(9), x - 0.06 * np.arange(1, 10)]
        pos = np.column_stack([xs, np.full(18, y), np.zeros(18)])
        return SimpleNamespace(n=18, module_positions=lambda: pos)

    assert ended(at(0.0, 0.0)) is None  # among the rocks
    assert ended(at(1.7, 0.2)) == fig7.OVER
    assert ended(at(1.7, -5.0)) == fig7.LEFT_BY_A_SIDE  # came round outside the pile
    assert ended(at(-1.0, 0.9)) == fig7.LEFT_BY_A_SIDE
    assert ended(at(-3.0, 0.0)) == fig7.BACKED_OUT
    x_min, x_max, y_min, y_max = fig7.pile_box("rocks:2200")
    assert x_min < -1.5 and y_min < 0 < y_max


def test_the_piles_far_edge_is_past_every_rocks_corner():
    from sim.physics.mujoco.worlds import parse_world_3d
    from tools.experiments.fig7 import pile_box
    edge = pile_box("rocks:2200")[1]
    corners = []
    for r in parse_world_3d("rocks:2200").rocks:
        c, s = math.cos(r.yaw), math.sin(r.yaw)
        corners += [r.centre[0] + c * dx * r.half[0] - s * dy * r.half[1]
                    for dx in (-1, 1) for dy in (-1, 1)]
    assert max(corners) <= edge < max(corners) + 0.11  # the half-diagonal bounds each box


def test_the_imu_short_variant_measures_the_estimate_in_every_family(tmp_path, capsys):
    """`sea experiment imu` in short runs: every world family's estimate against the truth,
    inside the targets, its pictures drawn, and the pairing of truth and estimate checked (a
    cycle's shift makes the yaw worse where the body turns)."""
    assert main(["experiment", "imu", "--time", "4", "--trials", "1", "--jobs", "2", "--out",
                 str(tmp_path), "--json", "--no-progress"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] and len(report["table"]) == 5
    assert all(row["yaw_max_deg"] < 1.0 for row in report["table"].values())
    doc = json.loads((tmp_path / "imu" / "imu.json").read_text())
    pegs = next(r for r in doc["runs"] if r["world"] == "pegs:8000")
    assert min(pegs["yaw_rms_deg_one_cycle_early_late"]) > pegs["yaw_rms_deg"]
    for name in ("imu-pegs.png", "imu-rocks.png"):
        assert (tmp_path / "imu" / name).stat().st_size > 10_000
