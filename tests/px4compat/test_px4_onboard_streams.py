"""ODOMETRY (30 Hz) and HIGHRES_IMU (50 Hz) on by default, as on PX4's onboard link, packed by
the fast path with the same content as pymavlink's, and not slowing a lockstep client that
ticks on LOCAL_POSITION_NED."""

from __future__ import annotations

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import common as M

from mavwire.packing import FrameWriter
from sitl_stub.server import StubServer
from sitl_stub.streams import StreamSchedule
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)


def _decode(frame: bytes):
    return M.MAVLink(None).parse_buffer(frame)[0]


def test_fast_odometry_and_highres_imu_frames_carry_the_same_fields_as_pymavlink():
    stub = StubServer(bind_port=0, remote=("127.0.0.1", 9))
    tel = stub.telemetry
    yaw = math.radians(30.0)
    q = (math.cos(yaw / 2), 0.05, -0.02, math.sin(yaw / 2))
    n = math.sqrt(sum(c * c for c in q))
    tel.pose = ((1.5, -2.0, -3.25), (0.8, 0.3, -0.2), tuple(c / n for c in q), (0.1, -0.2, 0.3))
    fast = tel.fast_frames(FrameWriter(M.MAVLink(None, 1, 1)))
    for name in ("odometry", "highres_imu"):
        got = _decode(fast[name]())
        ref = _decode(getattr(tel, name)().pack(M.MAVLink(None, 1, 1)))
        for field in ref.fieldnames:
            a, b = getattr(got, field), getattr(ref, field)
            assert (a == b) or (a != a and b != b) or a == pytest.approx(b, nan_ok=True), field
    odo = _decode(fast["odometry"]())
    assert (odo.frame_id, odo.child_frame_id) == (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD)
    # body-frame velocity of a (nearly) level vehicle yawed 30 degrees
    assert odo.vx == pytest.approx(0.8 * math.cos(yaw) + 0.3 * math.sin(yaw), abs=0.03)
    assert odo.vy == pytest.approx(-0.8 * math.sin(yaw) + 0.3 * math.cos(yaw), abs=0.03)
    assert math.isnan(odo.pose_covariance[0]) and odo.quality == 100
    imu = _decode(fast["highres_imu"]())
    assert math.sqrt(imu.xacc ** 2 + imu.yacc ** 2 + imu.zacc ** 2) == pytest.approx(9.80665,
                                                                                   rel=1e-5)
    assert imu.pressure_alt == pytest.approx(488.0 + 3.25)


async def test_odometry_30hz_and_highres_imu_50hz_without_asking():
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=20.0).start()
    client.target = ("127.0.0.1", stub.port)
    try:
        await asyncio.sleep(0.3)
        client.drain()
        t0 = stub.time_s
        await asyncio.sleep(1.0)
        got = client.drain()
        span = stub.time_s - t0
        odo = [m.time_usec for m in got if m.get_type() == "ODOMETRY"]
        imu = [m.time_usec for m in got if m.get_type() == "HIGHRES_IMU"]
        assert len(odo) / span == pytest.approx(30.0, rel=0.1)
        assert len(imu) / span == pytest.approx(50.0, rel=0.1)
        assert all(b > a for a, b in zip(odo, odo[1:]))
    finally:
        await stub.stop()
        client.close()


def test_lockstep_pose_is_the_stream_the_client_asked_for():
    s = StreamSchedule({"local_position_ned": 50.0, "odometry": 30.0, "attitude": 20.0},
                       ("local_position_ned", "odometry"))
    assert s.lockstep == {"local_position_ned"}          # nothing asked: LOCAL_POSITION_NED
    s.set_interval("odometry", 0.02, 1.0)                # a client ticking on ODOMETRY
    assert s.lockstep == {"odometry"}
    s.set_interval("local_position_ned", 0.02, 1.0)
    assert s.lockstep == {"odometry", "local_position_ned"}
    s.set_interval("odometry", 0.0, 1.0)                 # ODOMETRY off again
    assert s.lockstep == {"local_position_ned"}
    s.set_interval("attitude", 0.01, 1.0)                # not a pose stream
    assert s.lockstep == {"local_position_ned"}


def _att(stamp_ms: int = 0):
    return M.MAVLink_set_attitude_target_message(stamp_ms, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0, 0,
                                                 0, 0.5)


async def test_lockstep_client_ticking_on_local_position_never_waits_for_odometry():
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=float("inf"),
                            lockstep=True).start()
    client.target = ("127.0.0.1", stub.port)
    try:
        client.send(_att())
        answered = 0
        while answered < 150:
            m = await client.recv_match("LOCAL_POSITION_NED")
            client.send(_att(m.time_boot_ms))
            answered += 1
        c = stub.counters
        assert c["sent_odometry"] > 50
        # a pose tick (and lockstep wait) per LOCAL_POSITION_NED only, not per ODOMETRY
        assert c["pose_ticks"] == pytest.approx(c["sent_local_position_ned"], abs=2)
    finally:
        await stub.stop()
        client.close()
