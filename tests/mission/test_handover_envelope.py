"""The hand-over in the control tick (hold the autopilot's command, then the follower's
blend) and the envelope as a pure object."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.config import FollowerConfig
from companion.follower import Follower
from companion.mavlink_io.pose import Pose
from companion.mission.envelope import Envelope
from companion.mission.tick import ControlTick

TILTED = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)  # 0.2 rad roll
LEVEL = (1.0, 0.0, 0.0, 0.0)
DT = 0.02


class _Vehicle:
    armed, landed_state = True, "IN_AIR"

    def __init__(self) -> None:
        self.sent: list[tuple[tuple, float]] = []

    def send_attitude_target(self, q, thrust, time_s=None):
        self.sent.append((tuple(q), float(thrust)))
        return True


class _Recorder:
    def __init__(self, records: list) -> None:
        self.records = records

    def on_tick(self, r) -> None:
        self.records.append(r)


def _tick():
    """A streaming tick, its follower holding (0, 0, -1) with hover thrust 0.49."""
    vehicle = _Vehicle()
    tick = ControlTick(vehicle, converged_m=0.3, on_breach=lambda b: None,
                       say_event=lambda kind, msg: None)
    tick.follower = Follower(FollowerConfig(), hover_thrust=0.49)
    tick.follower.append_waypoint((0.0, 0.0, -1.0))
    tick.start_streaming()
    return tick, vehicle


def _poses(tick, t0, n, position=(0.0, 0.0, -1.0)):
    for k in range(n):
        t = t0 + k * DT
        tick.on_pose(Pose(t, np.array(position), np.zeros(3), np.array(LEVEL), t, 0.0))


def _roll(q):
    return 2.0 * math.atan2(q[1], q[0])


def test_the_tick_holds_the_autopilot_command_until_released_then_the_follower_blends():
    tick, vehicle = _tick()
    records = []
    tick.observers.append(_Recorder(records))
    tick.hold(TILTED, 0.30)
    _poses(tick, 10.0, 25)
    assert vehicle.sent == [(TILTED, 0.30)] * 25  # exactly the autopilot's command
    assert not tick.handover_done
    tick.release(1.0)
    assert tick.follower.handover_active and not tick.handover_done
    _poses(tick, 10.5, 60)
    after = vehicle.sent[25:]
    q0, th0 = after[0]
    assert th0 == pytest.approx(0.30) and q0 == pytest.approx(TILTED)  # weight 0 at the switch
    # The sent roll moves linearly in vehicle time from the autopilot's 0.2 rad to the
    # follower's own (unblended) roll, which the records carry; all of it after 1 s.
    own = [r.command.roll for r in records[25:]]
    for k in (5, 12, 25, 37):
        w = k * DT / 1.0
        assert _roll(after[k][0]) == pytest.approx((1 - w) * 0.2 + w * own[k], abs=1e-3)
    k_done = int(round(1.0 / DT))
    assert [_roll(q) for q, _ in after[k_done:]] == pytest.approx(own[k_done:], abs=1e-12)
    assert tick.handover_done
    thrusts = np.array([th for _, th in after])
    assert np.abs(np.diff(thrusts)).max() < 0.01  # no thrust step at or after the switch
    for q, _ in after:
        assert abs(math.sqrt(sum(c * c for c in q)) - 1.0) < 1e-12


def test_a_zero_blend_sends_the_follower_command_at_the_first_tick_after_release():
    tick, vehicle = _tick()
    tick.hold(TILTED, 0.30)
    _poses(tick, 0.0, 5)
    tick.release(0.0)
    _poses(tick, 0.1, 1)
    q, thrust = vehicle.sent[-1]
    assert tick.handover_done and _roll(q) == pytest.approx(0.0, abs=1e-9)
    # hovering at release: the follower's hover estimate is seeded from the held command
    assert thrust == pytest.approx(0.30 * math.cos(0.2), abs=1e-6)


def test_the_envelope_path_limits_arm_only_once_the_hand_over_is_done():
    tick, _ = _tick()
    tick.envelope = _env(bounds=None)
    tick.hold(LEVEL, 0.49)
    _poses(tick, 0.0, 10)
    assert not tick.envelope.path_armed  # holding: never
    tick.release(0.5)
    _poses(tick, 0.2, int(0.5 / DT))
    assert not tick.handover_done and not tick.envelope.path_armed  # blending: not yet
    _poses(tick, 0.7, 2)
    assert tick.handover_done and tick.envelope.path_armed


def test_release_without_a_hold_leaves_the_follower_alone():
    tick, vehicle = _tick()
    _poses(tick, 0.0, 3)
    tick.release(1.0)
    assert not tick.follower.handover_active and tick.handover_done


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
