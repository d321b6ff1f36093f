"""The Foxglove layout shipped as `docs/foxglove-layout.json`: a 3-D panel on `/scene`
following the robot's body frame (the estimated chassis's frame with it), plots of sigma_d,
F_sigma and the joints' torque (one line per index), the estimated heading and tilt, the loop's
lateness and skipped periods, and the Log panel on `/log`. Built with
foxglove-sdk's layout types, so it stays in the format Foxglove imports.

    python -m tools.logs.foxglove_layout > docs/foxglove-layout.json
"""

from __future__ import annotations

import json

import foxglove.layouts as fl


def _plot(title: str, *series: tuple[str, str], by_index: bool = True) -> fl.SplitItem:
    return fl.SplitItem(content=fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label,
                             array_expansion="byIndex" if by_index else None)
               for path, label in series], show_legend=True, legend_display="left")))


def layout() -> fl.Layout:
    three_d = fl.ThreeDeePanel(title="the robot (/scene)", config=fl.ThreeDeeConfig(
        follow_tf="body", follow_mode="follow-position",
        topics={"/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                "/com": fl.BaseRendererPoseTopicSettings(visible=True)}))
    plots = fl.SplitContainer(direction="column", items=[
        _plot("sigma_d (shape parameters)", ("/shape.sigma_d", "sigma_d")),
        _plot("F_sigma (force in shape space, eq. 7)", ("/shape.force", "F_sigma")),
        _plot("joint torque, N m", ("/joints.torque", "torque")),
        _plot("the body's heading and tilt (estimated, rad)", ("/chassis.yaw", "yaw"),
              ("/chassis.roll", "roll"), ("/chassis.pitch", "pitch"), by_index=False),
        _plot("loop: lateness (s) and skipped periods", ("/loop.lateness", "lateness"),
              ("/loop.skipped", "skipped"), by_index=False),
    ])
    log = fl.LogPanel(title="events (/log)", config=fl.LogConfig(topic_to_render="/log"))
    left = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=1, content=log)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=left), fl.SplitItem(proportion=2, content=plots)]))


def layout_json() -> str:
    """The layout as the JSON file Foxglove imports, indented for a diff."""
    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")
