"""Pose assembly rules (pure, no sockets)."""

from __future__ import annotations

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from companion.mavlink_io.pose import PoseAssembler
from companion.mavlink_io.px4_modes import decode_px4_mode, encode_px4_mode


def att(t_ms, q=(1.0, 0.0, 0.0, 0.0)):
    return NS(time_boot_ms=t_ms, q1=q[0], q2=q[1], q3=q[2], q4=q[3])


def lpn(t_ms, x=0.0, vx=0.0):
    return NS(time_boot_ms=t_ms, x=x, y=0.0, z=-1.0, vx=vx, vy=0.0, vz=0.0)


def test_local_position_is_the_tick_with_latest_attitude():
    a = PoseAssembler()
    assert a.local_position(lpn(10), 0.0) is None
    assert a.dropped["no_attitude"] == 1
    yaw = 0.3
    a.attitude(att(15, (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))))
    p = a.local_position(lpn(20, x=1.5, vx=0.2), 1.0)
    assert p.time_s == pytest.approx(0.020) and p.attitude_time_s == pytest.approx(0.015)
    np.testing.assert_allclose(p.position_ned, [1.5, 0, -1])
    np.testing.assert_allclose(p.q_wxyz, [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    assert p.received_monotonic_s == 1.0


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_fields_dropped(bad):
    a = PoseAssembler()
    a.attitude(att(1))
    assert a.local_position(lpn(2, x=bad), 0.0) is None
    a.attitude(att(3, (bad, 0, 0, 0)))
    a.attitude(att(4, (2.0, 0, 0, 0)))
    a.attitude(att(5, (0.0, 0, 0, 0)))
    assert a.dropped["invalid_position"] == 1 and a.dropped["invalid_attitude"] == 3


def test_out_of_order_and_duplicate_dropped_then_time_reset():
    a = PoseAssembler(reset_after_backwards=5)
    a.attitude(att(1))
    assert a.local_position(lpn(1000), 0.0) is not None
    assert a.local_position(lpn(1000), 0.0) is None  # duplicate stamp
    assert a.local_position(lpn(900), 0.0) is None  # backwards
    assert a.dropped["out_of_order"] == 2
    # An autopilot reboot: times restart near zero and keep coming.
    got = [a.local_position(lpn(10 + i), 0.0) for i in range(6)]
    assert got[-1] is not None and a.dropped["time_reset"] == 1


def test_odometry_body_velocity_rotated_to_ned():
    a = PoseAssembler("odometry")
    yaw = math.pi / 2  # facing east: body forward = NED east
    q = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    msg = NS(time_usec=2_000_000, frame_id=1, child_frame_id=12, x=1, y=2, z=-3,
             vx=1.0, vy=0.0, vz=0.0, q=q)
    p = a.odometry(msg, 0.0)
    assert p.time_s == 2.0
    np.testing.assert_allclose(p.velocity_ned, [0, 1, 0], atol=1e-12)
    assert a.local_position(lpn(5), 0.0) is None  # the other source is ignored
    bad_frame = NS(**{**msg.__dict__, "frame_id": 0, "time_usec": 3_000_000})
    assert a.odometry(bad_frame, 0.0) is None and a.dropped["odometry_frame"] == 1
    with pytest.raises(ValueError):
        PoseAssembler("gps")


def test_px4_modes_round_trip():
    for name in ("MANUAL", "ALTCTL", "POSCTL", "OFFBOARD", "STABILIZED", "ACRO",
                 "AUTO.TAKEOFF", "AUTO.LOITER", "AUTO.LAND", "AUTO.RTL", "AUTO.MISSION"):
        main, sub = encode_px4_mode(name)
        assert decode_px4_mode((main << 16) | (sub << 24)) == name
    assert encode_px4_mode("hold") == (4, 3) and encode_px4_mode("Land") == (4, 6)
    assert decode_px4_mode(6 << 16) == "OFFBOARD"
    assert decode_px4_mode((9 << 16)) == "UNKNOWN(9.0)"
    with pytest.raises(ValueError, match="unknown PX4 flight mode"):
        encode_px4_mode("TURBO")
