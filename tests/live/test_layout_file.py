"""The shipped Foxglove layout: valid JSON, Foxglove's layout shape, only channels we publish."""

from __future__ import annotations

import json

from companion.cli import main
from companion.live.layout import build_layout, layout_json, topics_of
from companion.logs.mcap import TOPICS


def test_companion_layout_prints_the_shipped_file(capsys):
    assert main(["layout"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out) == json.loads(layout_json())


def test_the_shipped_file_is_what_the_builder_makes():
    assert json.loads(layout_json()) == json.loads(build_layout().to_json())


def test_every_topic_it_shows_is_a_channel_we_publish_and_the_main_ones_are_shown():
    layout = json.loads(layout_json())
    topics = topics_of(layout)
    assert topics <= set(TOPICS), topics - set(TOPICS)
    assert {"/vehicle/pose", "/map", "/map/residual", "/vehicle/path", "/planner/spline", "/planner/waypoints",
            "/sensor/footprint", "/tracking/error", "/score", "/mission/phase", "/events"} <= topics


def test_panels_of_each_kind_the_issue_asks_for():
    text = layout_json()
    kinds = {p["panelType"] for p in _panels(json.loads(text)["content"])}
    assert {"ThreeDee", "Plot", "StateTransitions", "RawMessages", "Log"} <= kinds
    assert json.loads(text)["version"] == 1


def test_topics_of_finds_message_paths_and_3d_topics():
    layout = {"content": {"config": {"topics": {"/a": {}}, "paths": [{"value": "/b/c.x[0]"}], "topicPath": "/d"}}}
    assert topics_of(layout) == {"/a", "/b/c", "/d"}


def _panels(node):
    if node.get("type") == "panel":
        yield node
    for item in node.get("items", []):
        yield from _panels(item["content"])
