"""Pictures that show what the numbers say (issue 32, items 17 and 18): `sea log render` marks
the head in every moment, the start pose, and the centre of mass once a wave period, the very
points sim.world.progress measures between; `sea demo --goal` marks the goal, stops the run there
and says when it was reached."""

from __future__ import annotations

import json
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sim.world.progress import wave_period  # noqa: E402
from tools.cli import main  # noqa: E402
from tools.logs import render  # noqa: E402
from tools.logs.reader import read_messages, read_metadata  # noqa: E402


def labelled(ax) -> dict:
    return {line.get_label(): line for line in ax.get_lines()}


def test_the_overlay_draws_the_head_the_start_and_the_measured_samples(pegs_log, tmp_path,
                                                                      capsys, monkeypatch):
    seen = {}
    monkeypatch.setattr(render, "strip", lambda out, shots, view, title="", panels=4,
                        overlay=render.Overlay(): seen.update(shots=shots, overlay=overlay))
    from tools.cli.log import render_log
    render_log(str(pegs_log), str(tmp_path / "x.png"))
    overlay, shots = seen["overlay"], seen["shots"]
    run = read_metadata(pegs_log)["run"]
    world = [(t, m) for _, t, m in read_messages(pegs_log, {"/world"})
             if m.get("phase", "run") == "run"]
    assert np.allclose(overlay.start, world[0][1]["modules"])  # the pose the run began in
    # the samples are the summary's: their steps add up to its distance over its cycles
    period = wave_period(float(run["omega"]))
    capsys.readouterr()
    summary = main(["log", "info", str(pegs_log), "--json"])
    info = json.loads(capsys.readouterr().out)
    assert summary == 0 and info["progress"]["cycles"] == len(overlay.com_samples) - 1 >= 1
    steps = np.linalg.norm(np.diff(overlay.com_samples, axis=0), axis=1)
    assert math.isclose(steps.sum(), info["progress"]["distance_m"], rel_tol=1e-9)
    assert np.allclose(np.diff(overlay.com_times), period)
    # drawn: the head where the scene has module 1, the start, the samples up to the moment
    fig, ax = plt.subplots()
    shot = shots[len(shots) // 2]
    render.draw_overlay(ax, "top", shot, overlay, legend=True)
    lines = labelled(ax)
    head = render._head(shot)
    assert np.allclose(lines["head"].get_xydata()[0], head[:2])
    assert np.allclose(lines["start pose"].get_xydata(), overlay.start[:, :2])
    shown = lines["centre of mass, once a period"].get_xydata()
    assert len(shown) == int(np.sum(overlay.com_times <= shot.time + 1e-9))
    assert {t.get_text() for t in ax.get_legend().get_texts()} >= {"head", "start pose"}
    plt.close(fig)


def test_the_head_is_the_front_of_the_logged_body(pegs_log):
    """Module 1 is sim's head (module_positions is head first): at the start, the head is the
    end of the straight body nearer the far side of the board (+x, the way it goes)."""
    updates = [(t, m) for _, t, m in read_messages(pegs_log, {"/scene"})]
    first = render.shots(updates)[0]
    xs = [render._vec(e["cylinders"][0]["pose"]["position"])[0]
          for eid, e in first.entities.items() if eid.startswith("module")]
    assert math.isclose(render._head(first)[0], max(xs))


def test_a_goal_run_stops_at_the_goal_and_its_picture_marks_it(tmp_path, capsys,
                                                                 monkeypatch):
    seen = {}
    monkeypatch.setattr(render, "strip", lambda out, shots, view, title="", panels=4,
                        overlay=render.Overlay(): seen.update(shots=shots, overlay=overlay))
    log = tmp_path / "goal.mcap"
    code = main(["demo", "--goal", "1,0.3", "--duration", "40", "--log", str(log)])
    out = capsys.readouterr().out
    assert code == 0, out
    reached = float(out.split("reached in ")[1].split(" s")[0])
    ramp = float(read_metadata(log)["run"]["ramp"])
    last = max(t for _, t, _ in read_messages(log, {"/world"}))
    assert last < ramp + reached + 1.0 + ramp + 0.5  # the goal's tick, then the ramp out
    overlay = seen["overlay"]
    com0 = next(m["com"] for _, _, m in read_messages(log, {"/world"}))
    assert math.dist(overlay.goal, (com0[0] + 1.0, com0[1] + 0.3)) < 0.05
    assert overlay.goal_reach > 0 and f"reached at {reached:.1f} s" in overlay.note
    fig, ax = plt.subplots()
    render.draw_overlay(ax, "top", seen["shots"][-1], overlay, legend=True)
    assert np.allclose(labelled(ax)["goal"].get_xydata()[0], overlay.goal)
    plt.close(fig)
