"""`sea demo`'s plotter (tools/cli/warm_plot.py): the child that imports matplotlib during the
run draws the same picture `sea log plot` draws; when it is not ready, or cannot draw, the
caller draws it, with `sea log plot`'s errors."""

from __future__ import annotations

import pytest

from tools.cli.log_plot import plot_preset
from tools.cli.warm_plot import WarmPlot


def test_the_ready_child_draws_what_sea_log_plot_draws(run_log, tmp_path):
    plotter = WarmPlot()
    assert plotter.ready(timeout=60)
    plotter.draw(run_log, tmp_path / "child.png")
    assert plotter.by_child
    plot_preset(run_log, tmp_path / "here.png")
    assert (tmp_path / "child.png").read_bytes() == (tmp_path / "here.png").read_bytes()


def test_a_child_not_ready_leaves_the_drawing_to_the_caller(run_log, tmp_path):
    plotter = WarmPlot()  # asked at once: still importing
    plotter.draw(run_log, tmp_path / "now.png")
    assert not plotter.by_child and (tmp_path / "now.png").stat().st_size > 10_000


def test_a_log_the_child_cannot_draw_is_the_callers_error(tmp_path):
    empty = tmp_path / "empty.mcap"
    from tools.logs.run_log import McapLog
    log = McapLog(empty)
    log.write("/events", 0.0, {"level": "info", "kind": "x", "text": "no shape here"})
    log.close()
    plotter = WarmPlot()
    assert plotter.ready(timeout=60)
    with pytest.raises(ValueError, match="no /shape messages"):
        plotter.draw(empty, tmp_path / "x.png")
    assert not plotter.by_child and not (tmp_path / "x.png").exists()
