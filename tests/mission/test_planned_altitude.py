"""Issue 15, altitude per peak in the mission: a waypoint's planned altitude reaches the
follower's path (and the log), and the envelope's ceiling and vertical check follow it."""

import dataclasses

import numpy as np

from companion.config import CompanionConfig
from companion.follower.outer_loop import Follower
from companion.logs.flightlog import FlightLog
from companion.mission.envelope import Envelope
from companion.mission.mission import Mission
from companion.mission.observers import WaypointFeed
from companion.planner.plan_record import Waypoint

CONFIG = CompanionConfig()


class _Vehicle:
    pose = None  # no pose yet: the log stamps the waypoints at 0


def _mission(tmp_path):
    m = Mission(_Vehicle(), CONFIG, survey=None, log=FlightLog(tmp_path))
    m.tick.follower = Follower(CONFIG.follower, mass_kg=1.0, hover_thrust=0.5)
    e = CONFIG.mission.envelope
    m.tick.envelope = Envelope(vertical_m=e.vertical_m, horizontal_m=e.horizontal_m,
                               ceiling_down_m=-(CONFIG.mission.altitude_m + e.ceiling_margin_m))
    return m


def test_a_waypoint_altitude_reaches_the_follower(tmp_path):
    m = _mission(tmp_path)
    h0 = CONFIG.mission.altitude_m
    m.append((0.0, 0.0), "START")
    m.append((1.0, 0.0), "SPIRAL", h0 + 2.0)
    m.append((2.0, 0.0), "SPIRAL", None)
    m.append((3.0, 0.0), "SPIRAL", float("nan"))  # never NaN on the path: the mission's
    last = m.tick.follower.spline.last_waypoint
    assert last is not None and last[2] == -h0
    pts = m.tick.follower.spline.control_points
    downs = sorted({round(float(d), 6) for d in np.asarray(pts)[:, 2]})
    assert -(h0 + 2.0) in downs and -h0 in downs


def test_the_waypoint_feed_hands_the_planned_altitude_on(tmp_path):
    got = []

    class _F:
        remaining_segments = 0.0

    wp = Waypoint(np.array([1.0, 2.0]), "SPIRAL", 0, 0, 3.25)
    feed = WaypointFeed(_F(), lambda: wp, lambda: False, lambda *a: got.append(a), lambda: None)

    class _R:
        surveying = True

    feed.on_tick(_R())
    assert got == [(wp.xy, "SPIRAL", 3.25)]


def test_the_envelope_follows_the_planned_altitude(tmp_path):
    """Ceiling: mission altitude + margin at first; a waypoint planned 3 m higher raises it
    (and a lower one later does not lower it). Vertical: measured from the follower's target,
    which flies the planned altitude."""
    m = _mission(tmp_path)
    env = m.tick.envelope
    h0, margin = CONFIG.mission.altitude_m, CONFIG.mission.envelope.ceiling_margin_m
    high = (0.0, 0.0, -(h0 + 2.0))
    assert env.check(high, None).kind == "ceiling"
    m.append((0.0, 0.0), "SPIRAL", h0 + 3.0)
    assert env.ceiling_down_m == -(h0 + 3.0 + margin)
    assert env.check(high, None) is None
    m.append((1.0, 0.0), "SPIRAL", h0)
    assert env.ceiling_down_m == -(h0 + 3.0 + margin)
    env.arm()
    v = CONFIG.mission.envelope.vertical_m
    planned = (0.0, 0.0, -(h0 + 3.0))
    assert env.check((0.0, 0.0, -(h0 + 3.0) + 0.5 * v), planned) is None
    assert env.check((0.0, 0.0, -h0), planned).kind == "envelope_vertical"
