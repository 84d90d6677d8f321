"""``/planner/waypoints`` in chunks of bounded length (companion.logs.waypoint_strip)."""

import pytest

from companion.logs import waypoint_strip
from companion.logs.waypoint_strip import WaypointStrip


def _points(msg):
    """(entity id, points, metadata) of a message made by the recording ``line_entity`` below."""
    ns, eid, pts, rgba, thickness, meta = msg
    return eid, [tuple(p[:3]) for p in pts], {k: str(v) for k, v in meta.items()}


def test_every_message_is_bounded_and_the_chunks_join_into_the_whole_path(monkeypatch):
    # the SDK's SceneUpdate cannot be read back in Python: record what it is built from
    monkeypatch.setattr(waypoint_strip, "line_entity", lambda *a: (a[0], a[1], list(a[2]), *a[3:]))
    strip = WaypointStrip(chunk=4)
    wps = [(float(i), float(-i), -1.0, "SURVEY") for i in range(11)]
    sizes, last = [], {}
    for i, wp in enumerate(wps):
        eid, pts, meta = _points(strip.add(wp, ns=i))
        sizes.append(len(pts))
        last[eid] = pts
        assert meta["count"] == str(i + 1) and pts[-1] == wp[:3]
    assert max(sizes) == 5  # a chunk's 4 new points and the previous chunk's last
    assert sorted(last) == ["waypoints-0", "waypoints-1", "waypoints-2"]
    # the entities' last strips, joined at their shared points, are the whole path in order
    joined = last["waypoints-0"] + last["waypoints-1"][1:] + last["waypoints-2"][1:]
    assert joined == [wp[:3] for wp in wps]
    assert [(_points(m)[0], ns) for m, ns in strip.closed] == [("waypoints-0", 4), ("waypoints-1", 8)]


def test_the_real_message_is_a_scene_update():
    strip = WaypointStrip()
    assert type(strip.add((0.0, 0.0, -1.0, "SURVEY"), 0)).__name__ == "SceneUpdate"


def test_a_chunk_must_hold_a_waypoint():
    with pytest.raises(ValueError, match="chunk"):
        WaypointStrip(chunk=0)
