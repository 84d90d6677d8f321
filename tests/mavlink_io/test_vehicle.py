"""Vehicle (pymavlink backend) against the fake PX4 autopilot over loopback UDP."""

from __future__ import annotations

import asyncio
import dataclasses
import math

import numpy as np
import pytest

from companion.config import LinkConfig
from companion.mavlink_io.errors import CommandError, LinkError
from companion.mavlink_io.vehicle import Vehicle
from .fake_px4 import FakePX4


async def _pair(config: LinkConfig, **fake_kw):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", config)
    fake = await FakePX4.start(vehicle.transport.local_address[1], **fake_kw)
    return vehicle, fake


async def test_discovery_streams_and_pose(fast_link):
    vehicle, fake = await _pair(fast_link)
    try:
        await vehicle.connect()
        assert vehicle.autopilot == (1, 1)
        assert set(fake.intervals) == {31, 32, 245, 242}
        assert fake.intervals[32] == pytest.approx(1e6 / 50.0)
        fake.position = [1.0, -2.0, -3.0]
        pose = await vehicle.next_pose(timeout_s=2.0)
        pose2 = await vehicle.next_pose(timeout_s=2.0)
        assert pose2.time_s > pose.time_s
        np.testing.assert_allclose(pose2.position_ned, [1.0, -2.0, -3.0])
        np.testing.assert_allclose(pose2.velocity_ned, [0.1, 0.2, -0.3], rtol=1e-6)
        np.testing.assert_allclose(pose2.q_wxyz, [1, 0, 0, 0])
        assert vehicle.flight_mode == "AUTO.LOITER"
        assert vehicle.landed_state == "ON_GROUND"
        assert vehicle.heartbeat_age() < 1.0 and vehicle.pose_age() < 1.0
        assert vehicle.link_problem() is None
        # Our heartbeat: an onboard computer, component 191.
        hb = [m for m in fake.of_type("HEARTBEAT")]
        assert hb and hb[0].type == 18 and hb[0].autopilot == 8
        assert hb[0].get_srcComponent() == 191
    finally:
        await vehicle.close()
        fake.close()


async def test_arm_mode_takeoff_land_disarm(fast_link):
    vehicle, fake = await _pair(fast_link)
    try:
        await vehicle.connect()
        await vehicle.arm()
        await vehicle.wait_for(lambda v: v.armed, 2.0, "armed")
        await vehicle.set_mode("OFFBOARD")
        await vehicle.wait_for(lambda v: v.flight_mode == "OFFBOARD", 2.0, "OFFBOARD")
        assert fake.commands(176)[-1].param2 == 6.0 and fake.commands(176)[-1].param1 == 1.0
        await vehicle.set_mode("POSCTL")
        await vehicle.wait_for(lambda v: v.flight_mode == "POSCTL", 2.0, "POSCTL")
        await vehicle.hold()
        await vehicle.wait_for(lambda v: v.flight_mode == "AUTO.LOITER", 2.0, "hold")
        await vehicle.takeoff(2.5)  # no home altitude yet: MIS_TAKEOFF_ALT then NaN param7
        assert fake.of_type("PARAM_SET")[-1].param_id == "MIS_TAKEOFF_ALT"
        assert math.isnan(fake.commands(22)[-1].param7)
        await vehicle.land()
        await vehicle.wait_for(lambda v: v.flight_mode == "AUTO.LAND", 2.0, "land")
        await vehicle.disarm()
        await vehicle.wait_for(lambda v: not v.armed, 2.0, "disarmed")
        with pytest.raises(ValueError):
            await vehicle.set_mode("WARP")
        with pytest.raises(ValueError):
            await vehicle.takeoff(float("nan"))
    finally:
        await vehicle.close()
        fake.close()


async def test_denied_command_carries_result_and_statustext(fast_link):
    vehicle, fake = await _pair(fast_link)
    fake.behaviour[400] = "deny"
    fake.statustext[400] = "Arming denied: not ready"
    try:
        await vehicle.connect()
        with pytest.raises(CommandError) as err:
            await vehicle.arm()
        assert err.value.command == 400 and err.value.result == 2
        assert err.value.statustext == "Arming denied: not ready"
        assert "DENIED" in str(err.value)
        assert len(fake.commands(400)) == 1  # a denial is final, no retry
    finally:
        await vehicle.close()
        fake.close()


async def test_unacked_command_retries_then_times_out(fast_link):
    vehicle, fake = await _pair(fast_link)
    fake.behaviour[400] = "ignore"
    try:
        await vehicle.connect()
        with pytest.raises(CommandError) as err:
            await vehicle.arm()
        assert err.value.result is None and err.value.timed_out
        sent = fake.commands(400)
        assert [m.confirmation for m in sent] == [0, 1, 2]  # command_retries = 2
    finally:
        await vehicle.close()
        fake.close()


async def test_in_progress_then_accepted(fast_link):
    vehicle, fake = await _pair(fast_link)
    fake.behaviour[176] = "in_progress"
    try:
        await vehicle.connect()
        await vehicle.set_mode("OFFBOARD")  # IN_PROGRESS then ACCEPTED 0.3 s later
        assert len(fake.commands(176)) == 1  # no resend after IN_PROGRESS
    finally:
        await vehicle.close()
        fake.close()


async def test_invalid_and_foreign_telemetry_is_dropped(fast_link):
    vehicle, fake = await _pair(fast_link)
    try:
        await vehicle.connect()
        await vehicle.next_pose(2.0)
        from pymavlink.dialects.v20 import common as mav
        # NaN position, out-of-order timestamp, another system's telemetry.
        fake.send(mav.MAVLink_local_position_ned_message(fake.time_ms() + 5000, float("nan"),
                                                         0, 0, 0, 0, 0))
        fake.send(mav.MAVLink_local_position_ned_message(1, 0, 0, 0, 0, 0, 0))
        other = mav.MAVLink(None, 42, 1)
        fake.send_raw(mav.MAVLink_local_position_ned_message(10**8, 9, 9, 9, 0, 0, 0)
                      .pack(other))
        fake.bad_q = True
        await asyncio.sleep(0.3)
        drops = vehicle.drop_counts()
        assert drops["invalid_position"] >= 1
        assert drops["out_of_order"] >= 1
        assert drops["other_system"] >= 1
        assert drops["invalid_attitude"] >= 1
        assert np.all(np.isfinite(vehicle.pose.position_ned))
        assert tuple(vehicle.pose.position_ned) != (9, 9, 9)
    finally:
        await vehicle.close()
        fake.close()


async def test_connect_timeout_and_link_health(fast_link):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    try:
        assert vehicle.heartbeat_age() == math.inf and vehicle.pose_age() == math.inf
        with pytest.raises(LinkError, match="no autopilot"):
            await vehicle.connect(timeout_s=0.3)
        with pytest.raises(LinkError):
            vehicle.send_attitude_target([1, 0, 0, 0], 0.5)
    finally:
        await vehicle.close()


async def test_heartbeat_loss_is_visible(fast_link):
    vehicle, fake = await _pair(fast_link)
    try:
        await vehicle.connect()
        assert vehicle.heartbeat_age() < 0.5
        assert vehicle.link_problem() is None or "pose" in vehicle.link_problem()
        fake.send_heartbeat = False
        await asyncio.sleep(0.6)
        assert vehicle.heartbeat_age() > 0.35
        vehicle.config = dataclasses.replace(vehicle.config, heartbeat_timeout_s=0.3)
        assert vehicle.link_problem().startswith("heartbeat lost")
    finally:
        await vehicle.close()
        fake.close()


async def test_attitude_target_on_the_wire(fast_link):
    vehicle, fake = await _pair(fast_link)
    try:
        await vehicle.connect()
        s = math.sin(0.1)
        assert vehicle.send_attitude_target([math.cos(0.1), s, 0, 0], 0.55, time_s=12.345)
        await asyncio.sleep(0.1)
        sat = fake.of_type("SET_ATTITUDE_TARGET")
        assert len(sat) == 1
        m = sat[0]
        assert m.type_mask == 7 and m.target_system == 1 and m.target_component == 1
        assert m.time_boot_ms == 12345
        np.testing.assert_allclose(m.q, [math.cos(0.1), s, 0, 0], rtol=1e-6)
        assert m.thrust == pytest.approx(0.55)
        assert (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate) == (0, 0, 0)
    finally:
        await vehicle.close()
        fake.close()


async def test_close_ends_pose_stream(fast_link):
    vehicle, fake = await _pair(fast_link)
    try:
        await vehicle.connect()
        got = []

        async def reader():
            async for pose in vehicle.poses():
                got.append(pose)

        task = asyncio.create_task(reader())
        await asyncio.sleep(0.2)
        await vehicle.close()
        with pytest.raises(LinkError):
            await asyncio.wait_for(task, 1.0)
        assert got
    finally:
        await vehicle.close()
        fake.close()


async def test_ack_for_another_gcs_is_ignored(fast_link):
    vehicle, fake = await _pair(fast_link)
    fake.behaviour[400] = "ignore"
    try:
        await vehicle.connect()
        from pymavlink.dialects.v20 import common as mav

        async def foreign_acks():
            for _ in range(10):
                fake.send(mav.MAVLink_command_ack_message(400, 0, 0, 0, 255, 190))
                await asyncio.sleep(0.05)

        spam = asyncio.create_task(foreign_acks())
        with pytest.raises(CommandError) as err:
            await vehicle.arm()
        await spam
        assert err.value.timed_out
        assert vehicle.drop_counts()["ack_not_for_us"] >= 5
    finally:
        await vehicle.close()
        fake.close()
