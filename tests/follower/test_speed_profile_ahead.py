"""The speed profile ahead (issue 11 bug, issue 12 item 2): brake to the end point and before
reversals smoothly, including reversals made by waypoints appended late."""

import math

import numpy as np
import pytest

from companion.config import FollowerConfig
from companion.follower import Follower, StreamingBSpline, VirtualTarget
from testkit.point_mass import LaggedPointMass

DT = 0.02
CFG = FollowerConfig()
# The target's speed-rate limit: max(start_acceleration, 1.15 braking_deceleration), 1.5 m/s^2.
A_MAX = max(CFG.start_acceleration, 1.2 * CFG.braking_deceleration)


def make_target(spline):
    return VirtualTarget(
        spline, v_des=CFG.v_des, sigmoid_c=CFG.sigmoid_c,
        max_lateral_acceleration=CFG.max_lateral_acceleration,
        start_acceleration=CFG.start_acceleration,
        braking_deceleration=CFG.braking_deceleration, max_gamma_step=CFG.max_gamma_step,
    )


def transit_spline(distance):
    """The mission's transit: the hold point, then the start entered 3 times (ends at rest)."""
    s = StreamingBSpline()
    s.append((0.0, 0.0, -1.0))
    for _ in range(3):
        s.append((distance, 0.0, -1.0))
    return s


@pytest.mark.parametrize("distance", [0.5, 2.0, 5.0])
def test_transit_brakes_smoothly_to_the_end_point(distance):
    """Issue 11 bug: the target stopped at about 2/3 of the last segment, then restarted."""
    s = transit_spline(distance)
    tgt = make_target(s)
    speeds, gammas = [], []
    for k in range(int(60.0 / DT)):
        st = tgt.advance(0.0 if k == 0 else DT, 0.0)
        speeds.append(st.speed)
        gammas.append(st.gamma)
        if st.waiting_at_end:
            break
    speeds = np.array(speeds)
    assert tgt.waiting_at_end
    peak = int(np.argmax(speeds))
    # Up, then down: monotone on each side of the peak (no stop and restart).
    assert np.all(np.diff(speeds[: peak + 1]) >= -1e-9)
    assert np.all(np.diff(speeds[peak:]) <= 1e-9)
    assert np.abs(np.diff(speeds)).max() <= A_MAX * DT + 1e-9
    # It only comes to rest on the end point.
    moving = speeds[1:-1]
    assert moving.min() > 0.0


def test_transit_tilt_never_swings():
    """The follower on the transit: the tilt command changes by a few degrees per tick at most
    (the stop-and-restart made it swing by up to 34 deg in one tick)."""
    veh = LaggedPointMass(position=(0.0, 0.0, -1.0))
    fol = Follower(CFG)
    fol.append_waypoint((0.0, 0.0, -1.0))
    for _ in range(3):
        fol.append_waypoint((4.0, 3.0, -1.0))
    tilts = []
    for k in range(int(20.0 / DT)):
        cmd = fol.tick(0.0 if k == 0 else DT, veh.position.tolist(), veh.velocity.tolist())
        veh.command(cmd.quaternion, cmd.thrust)
        veh.step(DT)
        tilts.append(math.degrees(math.hypot(cmd.roll, cmd.pitch)))
    assert fol.waiting_at_end
    # The start ramp's and the braking's accelerations (1.5 and 1 m/s^2) begin and end with
    # steps of at most 9 deg; the stop and restart swung the tilt by 16 deg here.
    assert np.abs(np.diff(tilts)).max() < 10.0
    assert np.linalg.norm(veh.position - (4.0, 3.0, -1.0)) < 0.05


@pytest.mark.parametrize("exact_line", [True, False])
def test_a_reversal_appended_late_slows_the_target_before_it(exact_line):
    """Issue 12: a path running north, then waypoints appended one at a time (the mission
    appends while fewer than 3 segments remain) that reverse it."""
    north = [(float(n), 0.0, -1.0) for n in range(6)]
    back = [(float(n), 0.0 if exact_line else 0.05 * (6 - n), -1.0) for n in range(4, -4, -1)]
    s = StreamingBSpline(north[:4])
    tgt = make_target(s)
    feed = north[4:] + back
    speeds, norths = [], []
    for k in range(int(40.0 / DT)):
        while feed and tgt.remaining_segments < 3.0:
            s.append(feed.pop(0))
        st = tgt.advance(0.0 if k == 0 else DT, 0.0)
        speeds.append(st.speed)
        norths.append(st.point.position[0])
        if st.waiting_at_end and not feed:
            break
    speeds, norths = np.array(speeds), np.array(norths)
    turn = int(np.argmax(norths))
    assert norths[turn] > 4.5 and norths[-1] < 0.0  # it went up north and came back
    assert speeds[turn] <= 0.1  # slowed down before the reversal, not after
    assert np.abs(np.diff(speeds)).max() <= A_MAX * DT + 1e-9
    # Slowing starts ahead of the reversal: 0.3 s before it the target is already slower.
    assert speeds[turn - int(0.3 / DT)] < 0.6 * CFG.v_des


def test_speed_change_is_bounded_even_when_the_error_jumps():
    s = StreamingBSpline([(float(n), 0.0, -1.0) for n in range(12)])
    tgt = make_target(s)
    speeds = []
    for k in range(int(6.0 / DT)):
        err = 0.0 if k < 150 else 3.0  # sigma drops from 1 to about 0.1 in one tick
        speeds.append(tgt.advance(0.0 if k == 0 else DT, err).speed)
    assert np.abs(np.diff(speeds)).max() <= A_MAX * DT + 1e-9
    assert speeds[-1] < 0.2 * CFG.v_des  # and it does slow down
