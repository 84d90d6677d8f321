"""The hand-over blend and the envelope, as pure objects (no vehicle)."""

from __future__ import annotations

import math

import pytest

from companion.mission.blend import HandoverBlend
from companion.mission.envelope import Envelope

TILTED = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)  # 0.2 rad roll
LEVEL = (1.0, 0.0, 0.0, 0.0)


def test_blend_holds_the_autopilot_command_until_released_then_ramps_linearly():
    b = HandoverBlend(1.0)
    b.start(TILTED, 0.30)
    q, th = b.apply(10.0, LEVEL, 0.60)
    assert th == pytest.approx(0.30) and q == pytest.approx(TILTED)
    q, th = b.apply(10.5, LEVEL, 0.60)  # still not released: the autopilot's own command
    assert th == pytest.approx(0.30)
    b.release()
    _, th0 = b.apply(20.0, LEVEL, 0.60)  # first tick after release: weight 0
    assert th0 == pytest.approx(0.30)
    q, th = b.apply(20.25, LEVEL, 0.60)
    assert th == pytest.approx(0.30 + 0.25 * 0.30)
    roll = 2.0 * math.atan2(q[1], q[0])
    assert 0.14 < roll < 0.16  # three quarters of 0.2 rad left
    assert abs(math.sqrt(sum(c * c for c in q)) - 1.0) < 1e-12
    q, th = b.apply(21.0, LEVEL, 0.60)
    assert b.done and th == 0.60 and q == LEVEL
    assert b.apply(21.1, TILTED, 0.5) == (TILTED, 0.5)


def test_blend_takes_the_short_way_round_for_a_sign_flipped_quaternion():
    b = HandoverBlend(1.0)
    b.start(LEVEL, 0.5)
    b.release()
    b.apply(0.0, LEVEL, 0.5)
    q, _ = b.apply(0.5, tuple(-c for c in TILTED), 0.5)
    assert q[0] > 0.99  # half-way to 0.2 rad roll, not through a full turn


def test_zero_blend_is_done_at_release_and_a_negative_one_is_refused():
    b = HandoverBlend(0.0)
    b.start(TILTED, 0.3)
    assert b.apply(0.0, LEVEL, 0.6) == (TILTED, 0.3)
    b.release()
    assert b.apply(0.0, LEVEL, 0.6) == (LEVEL, 0.6)
    with pytest.raises(ValueError, match="handover_blend_s"):
        HandoverBlend(-1.0)


def _env(**kw):
    args = dict(vertical_m=1.0, horizontal_m=3.0, ceiling_down_m=-2.5, bounds=(-10, 10, -5, 5),
                geofence_margin_m=2.0)
    args.update(kw)
    return Envelope(**args)


def test_envelope_path_limits_count_only_once_armed():
    e = _env()
    target = (0.0, 0.0, -1.0)
    assert e.check((0.0, 0.0, -2.2), target) is None  # 1.2 m off, but not armed yet
    e.arm()
    assert e.check((0.0, 0.0, -1.9), target) is None
    assert e.check((0.0, 0.0, -2.2), target).kind == "envelope_vertical"
    assert e.check((2.0, 2.5, -1.0), target).kind == "envelope_horizontal"
    assert e.check((2.0, 2.0, -1.0), target) is None  # 2.83 m < 3 m


def test_geofence_and_ceiling_hold_before_arming():
    e = _env()
    assert e.check((11.9, 0.0, -1.0), None) is None  # inside the 2 m margin
    b = e.check((12.1, 0.0, -1.0), None)
    assert b.kind == "geofence" and "12.10" in b.detail
    assert e.check((0.0, -7.5, -1.0), None).kind == "geofence"
    assert e.check((0.0, 0.0, -2.6), None).kind == "ceiling"
    assert _env(bounds=None).check((100.0, 100.0, -1.0), None) is None  # no map, no fence
