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


# ---------------------------------------------------------------- discovery, parameters, ownership
class _ParamPX4(FakePX4):
    """The fake plus PARAM_REQUEST_READ answers and PX4's own ATTITUDE_TARGET stream."""

    params = {"MPC_THR_HOVER": 0.3}

    def datagram_received(self, data: bytes, addr) -> None:
        before = len(self.received)
        super().datagram_received(data, addr)
        for m in self.received[before:]:
            if m.get_type() == "PARAM_REQUEST_READ" and m.param_id in self.params:
                self.send(self.mav_param(m.param_id))

    def mav_param(self, name: str):
        from pymavlink.dialects.v20 import common as mav

        return mav.MAVLink_param_value_message(name.encode(), self.params[name], 9, 1, 0)

    async def stream_targets(self, thrust: float, n: int) -> None:
        from pymavlink.dialects.v20 import common as mav

        for _ in range(n):
            self.send(mav.MAVLink_attitude_target_message(self.time_ms(), 7, [1, 0, 0, 0], 0, 0, 0, thrust))
            await asyncio.sleep(0.02)


async def test_read_param_and_the_autopilots_own_attitude_target(fast_link):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    fake = await _ParamPX4.start(vehicle.transport.local_address[1])
    try:
        await vehicle.connect()
        assert await vehicle.read_param("MPC_THR_HOVER") == pytest.approx(0.3)
        with pytest.raises(CommandError, match="NO_SUCH_PARAM|PARAM_REQUEST_READ"):
            await vehicle.read_param("NO_SUCH_PARAM", timeout_s=0.1)
        assert vehicle.last_attitude_target() is None
        t0 = (await vehicle.next_pose(2.0)).time_s
        await fake.stream_targets(0.31, 10)
        mean, count = vehicle.mean_commanded_thrust(t0)
        assert count == 10 and mean == pytest.approx(0.31, abs=1e-6)
        assert vehicle.last_attitude_target().q_wxyz == (1.0, 0.0, 0.0, 0.0)
        assert vehicle.control_role == "hold"  # AUTO.LOITER, flavour-neutral
    finally:
        await vehicle.close()
        fake.close()


async def test_discovery_waits_for_a_heartbeat_stream_and_prefers_the_pose_sender(fast_link):
    """A forged HEARTBEAT stream of system 7 (no pose) loses to the autopilot that sends pose."""
    from pymavlink.dialects.v20 import common as mav

    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    port = vehicle.transport.local_address[1]
    loop = asyncio.get_running_loop()
    forger_tx, _ = await loop.create_datagram_endpoint(asyncio.DatagramProtocol,
                                                       remote_addr=("127.0.0.1", port))
    forger = mav.MAVLink(None, 7, 1)

    async def forge():
        for _ in range(40):
            forger_tx.sendto(mav.MAVLink_heartbeat_message(2, 12, 1, 0, 4, 3).pack(forger))
            await asyncio.sleep(0.1)

    forging = loop.create_task(forge())
    fake = await FakePX4.start(port, stream_always=True)
    try:
        found = await vehicle.wait_autopilot(3.0)
        assert found == (1, 1)
        assert vehicle.dropped["before_discovery"] >= 3  # it waited for a consistent stream
    finally:
        forging.cancel()
        forger_tx.close()
        await vehicle.close()
        fake.close()


async def test_a_single_heartbeat_is_not_an_autopilot(fast_link):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    fake = await FakePX4.start(vehicle.transport.local_address[1])
    try:
        await asyncio.sleep(0.05)
        fake.send_heartbeat = False  # at most one heartbeat got out
        with pytest.raises(LinkError, match="no autopilot"):
            await vehicle.wait_autopilot(0.8)
    finally:
        await vehicle.close()
        fake.close()
