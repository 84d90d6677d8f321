"""The Foxglove layout shipped with the package (``companion layout > survey.json``), issue 16.

``build_layout()`` describes it with Foxglove's own layout types (``foxglove.layouts``): a 3D
view (pose, commanded attitude, flown path, planned spline and waypoints, footprint, map), a
top view of the residual map with the path and footprint, plots of tracking error and score,
setpoint thrust, the phase as state transitions, the event log and the raw score messages.
``survey_layout.json`` beside this module is its output (a test holds them equal);
``layout_json()`` reads that file, ``topics_of(layout)`` lists every topic a layout names.
"""

from __future__ import annotations

import json
import re
from importlib import resources

import foxglove.layouts as fl

__all__ = ["build_layout", "layout_json", "topics_of", "LAYOUT_FILE"]

LAYOUT_FILE = "survey_layout.json"
_GRID = dict(color_mode="colormap", color_field="value", color_map="turbo", explicit_alpha=0.8)


def _scene(top: bool) -> fl.ThreeDeePanel:
    topics = {
        "/vehicle/pose": fl.BaseRendererPoseTopicSettings(visible=True, type="arrow", color="#ff3030"),
        "/setpoint/attitude": fl.BaseRendererPoseTopicSettings(visible=not top, type="axis", axis_scale=0.5),
        "/vehicle/path": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
        "/planner/spline": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
        "/planner/waypoints": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
        "/sensor/footprint": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
        "/map": fl.BaseRendererGridTopicSettings(visible=not top, **_GRID),
        "/map/residual": fl.BaseRendererGridTopicSettings(visible=top, **_GRID),
    }
    camera = (fl.ThreeDeeCameraState(perspective=False, distance=40.0, phi=0.0, theta_offset=0.0) if top else
              fl.ThreeDeeCameraState(perspective=True, distance=30.0, phi=55.0, theta_offset=45.0))
    return fl.ThreeDeePanel(title="top view: residual map, path, footprint" if top else "3D: pose, path, plan, map",
                            config=fl.ThreeDeeConfig(topics=topics, camera_state=camera, follow_tf="world",
                                                     fixed_frame="world", follow_mode="follow-none"))


def _plot(title: str, series: list[tuple[str, str]]) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=v, label=label, timestamp_method="receiveTime") for v, label in series],
        show_legend=True))


def build_layout() -> fl.Layout:
    plots = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(content=_plot("tracking error (m)", [("/tracking/error.position_error", "error now"),
                                                         ("/score.rmse_m", "RMSE so far")])),
        fl.SplitItem(content=_plot("surveillance score", [("/score.score_total", "score (eq. 1.2)"),
                                                         ("/score.score", "current map")])),
        fl.SplitItem(content=_plot("thrust", [("/setpoint.thrust", "thrust"), ("/setpoint.hover_thrust", "hover")])),
        fl.SplitItem(proportion=0.6, content=fl.StateTransitionsPanel(title="phase", config=fl.StateTransitionsConfig(
            paths=[fl.StateTransitionsSeries(value="/mission/phase.phase", label="phase")]))),
    ])
    bottom = fl.SplitContainer(direction="row", items=[
        fl.SplitItem(content=fl.LogPanel(title="events and failsafes", config=fl.LogConfig(topic_to_render="/events"))),
        fl.SplitItem(content=fl.RawMessagesPanel(title="score", config=fl.RawMessagesConfig(topic_path="/score"))),
        fl.SplitItem(content=fl.RawMessagesPanel(title="failsafes", config=fl.RawMessagesConfig(topic_path="/failsafes"))),
    ])
    views = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="row", items=[
            fl.SplitItem(content=_scene(top=False)), fl.SplitItem(content=_scene(top=True))])),
        fl.SplitItem(proportion=1, content=bottom),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=views), fl.SplitItem(proportion=1, content=plots)]))


def layout_json() -> str:
    """The shipped layout file's text."""
    return resources.files("companion.live").joinpath(LAYOUT_FILE).read_text()


_TOPIC = re.compile(r"^(/[A-Za-z0-9_/]+?)(?:\.|$)")


def topics_of(layout: dict) -> set[str]:
    """Every topic a layout refers to: 3D panels' ``topics`` keys, and the topic of every
    message path (``/topic.field``) or ``topicToRender``."""
    out: set[str] = set()

    def walk(node, key=None) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                if k == "topics" and isinstance(v, dict):
                    out.update(v)
                walk(v, k)
        elif isinstance(node, list):
            for v in node:
                walk(v, key)
        elif isinstance(node, str) and key in ("value", "topicPath", "topicToRender"):
            m = _TOPIC.match(node)
            if m:
                out.add(m.group(1))

    walk(layout)
    return out


if __name__ == "__main__":  # regenerate the shipped file: python -m companion.live.layout
    print(json.dumps(json.loads(build_layout().to_json()), indent=2))
