"""The stub over raw pymavlink: what MAVSDK does not cover (drops, rates, params, failsafe)."""

from __future__ import annotations

import asyncio
import math
import struct

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)

LOITER = (4 << 16) | (3 << 24)
OFFBOARD = 6 << 16


async def _pair(**kw):
    client = RawClient()
    kw.setdefault("speed", 20.0)
    stub = await StubServer(bind_port=0, remote=client.addr, **kw).start()
    client.target = ("127.0.0.1", stub.port)
    client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    return stub, client


def _att(client, q=(1.0, 0.0, 0.0, 0.0), thrust=0.5, mask=7, target=1):
    return client.send(M.MAVLink_set_attitude_target_message(0, target, 1, mask, list(q), 0.0,
                                                             0.0, 0.0, thrust))


async def _stream(client, stub, seconds: float, thrust=0.5):
    """Stream attitude setpoints at ~50 Hz of sim time for ``seconds`` of sim time."""
    t_end = stub.time_s + seconds
    while stub.time_s < t_end:
        _att(client, thrust=thrust)
        await asyncio.sleep(0.02 / stub.speed)


async def _takeoff(stub, client):
    assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
    assert (await client.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == 0
    assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed, 10)


async def test_heartbeat_is_px4_quadrotor_with_custom_mode_and_instance_ids():
    stub, client = await _pair(instance=3)
    try:
        hb = await client.recv_match("HEARTBEAT")
        assert hb.get_srcSystem() == 4 and hb.get_srcComponent() == 1
        assert (hb.type, hb.autopilot) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4)
        assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        assert hb.custom_mode == LOITER
        ack = await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=(4, 1))
        assert ack.result == M.MAV_RESULT_ACCEPTED and ack.target_system == 255
        hb = await client.recv_match("HEARTBEAT", lambda m: m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        assert hb.system_status == M.MAV_STATE_ACTIVE
    finally:
        await stub.stop()
        client.close()


async def test_offboard_refused_without_stream_then_accepted_with_one():
    stub, client = await _pair()
    try:
        ack = await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)
        assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
        text = await client.recv_match("STATUSTEXT")
        assert "Offboard" in text.text
        assert stub.mode == "AUTO.LOITER"
        await _stream(client, stub, 0.3)
        ack = await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        hb = await client.recv_match("HEARTBEAT", lambda m: m.custom_mode == OFFBOARD)
        assert hb.base_mode & M.MAV_MODE_FLAG_GUIDED_ENABLED
        # Unknown/unsupported modes are refused, COMMAND_INT works like COMMAND_LONG.
        ack = await client.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 5)  # AUTO.RTL: not in the stub
        assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
        ack = await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 7)
        assert ack.result == M.MAV_RESULT_UNSUPPORTED
        # no setpoint within COM_OF_LOSS_T (1 s): arming in OFFBOARD is refused
        last = stub.sim.autopilot.setpoint_times[1]
        assert await stub.wait_until(lambda s: s.time_s > last + 1.1, 5)
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 1
        await _stream(client, stub, 0.3)
        client.send(M.MAVLink_command_int_message(1, 1, 0, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0,
                                                  1, 0, 0, 0, 0, 0, 0))
        ack = await client.recv_match("COMMAND_ACK", lambda m: m.command == 400)
        assert ack.result == 0 and stub.armed
    finally:
        await stub.stop()
        client.close()


async def test_offboard_loss_failsafe_hold_then_land_then_auto_disarm():
    stub, client = await _pair()
    try:
        await _takeoff(stub, client)
        await _stream(client, stub, 0.3, thrust=0.49)
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)).result == 0
        await _stream(client, stub, 1.0, thrust=0.49)
        t_stop = stub.time_s
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER", 5, poll_s=0.001)
        t_hold = stub.time_s
        last_setpoint = stub.sim.autopilot.setpoint_times[1]
        assert last_setpoint <= t_stop + 0.05
        assert 1.0 <= t_hold - last_setpoint <= 1.15   # COM_OF_LOSS_T = 1.0 s (+ poll jitter)
        hb = await client.recv_match("HEARTBEAT", lambda m: m.custom_mode == LOITER)
        assert hb.system_status == M.MAV_STATE_CRITICAL
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LAND", 5, poll_s=0.001)
        assert 4.8 <= stub.time_s - t_hold <= 5.3      # COM_FAIL_ACT_T = 5 s
        assert await stub.wait_until(lambda s: not s.armed, 10)
        assert stub.landed
        texts = [m.text for m in client.received if m.get_type() == "STATUSTEXT"]
        assert any("Failsafe" in t for t in texts)
    finally:
        await stub.stop()
        client.close()


async def test_disarm_refused_in_air_with_reason():
    stub, client = await _pair()
    try:
        await _takeoff(stub, client)
        ack = await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)
        assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
        assert "not landed" in (await client.recv_match("STATUSTEXT")).text
        assert stub.armed
        ack = await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196)   # forced
        assert ack.result == M.MAV_RESULT_ACCEPTED and not stub.armed
    finally:
        await stub.stop()
        client.close()


async def test_bad_frames_and_setpoints_are_dropped_counted_and_never_flown():
    stub, client = await _pair()
    try:
        await client.recv_match("HEARTBEAT")
        _att(client, q=(math.nan,) * 4)
        _att(client, q=(1.0, 0.2, 0.0, 0.0))                 # non-unit
        _att(client, thrust=1.5)                              # thrust outside 0..1
        _att(client, thrust=math.nan)
        _att(client, target=7)                                # another vehicle's
        client.send(M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, math.nan, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0))
        client.send(M.MAVLink_command_long_message(9, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        good = bytearray(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0,
                                                               0.5).pack(client.mav))
        bad_crc = bytearray(good)
        bad_crc[-1] ^= 0xFF
        client.send_raw(bytes(bad_crc))
        client.send_raw(b"\x00\x01garbage\xff" * 3)
        client.send_raw(bytes(good[:9]))                      # truncated
        unknown = bytearray(good)
        unknown[7:10] = b"\x39\x30\x00"                       # message id 12345
        client.send_raw(bytes(unknown))
        await asyncio.sleep(0.2)
        c = stub.counters
        assert c["nan_setpoint"] == 3 and c["nonunit_quaternion"] == 1 and c["bad_setpoint"] == 1
        assert c["foreign_target"] == 2
        assert c["malformed"] >= 3 and c["unknown_message"] == 1
        assert c["setpoints"] == 0 and stub.sim.autopilot.setpoint is None and not stub.armed
        # Counters are also on the wire as NAMED_VALUE_INT.
        nv = await client.recv_match("NAMED_VALUE_INT", lambda m: m.name == "D_NAN" and m.value,
                                     timeout=10)
        assert nv.value == 3
        _att(client)
        await asyncio.sleep(0.1)
        assert stub.counters["setpoints"] == 1
    finally:
        await stub.stop()
        client.close()


async def test_set_message_interval_rates_within_2_percent():
    stub, client = await _pair(speed=50.0)
    try:
        lpn, odo = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_ODOMETRY
        assert (await client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, lpn, 1e6 / 30)).result == 0
        assert (await client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, odo, 1e6 / 25)).result == 0
        await asyncio.sleep(0.05)   # a later request at the same rate stays in phase
        aq = M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
        assert (await client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, aq, 1e6 / 30)).result == 0
        assert (await client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 4242, 1e5)).result == M.MAV_RESULT_DENIED
        client.drain()
        client.received.clear()
        t0 = stub.time_s
        await stub.wait_until(lambda s: s.time_s > t0 + 6.0, 10)
        msgs = client.drain()
        lp = [m.time_boot_ms for m in msgs if m.get_type() == "LOCAL_POSITION_NED"]
        od = [m.time_usec for m in msgs if m.get_type() == "ODOMETRY"]
        att = {m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE_QUATERNION"}
        assert set(lp[1:]) <= att
        rate_lp = (len(lp) - 1) / ((lp[-1] - lp[0]) / 1e3)
        rate_od = (len(od) - 1) / ((od[-1] - od[0]) / 1e6)
        assert rate_lp == pytest.approx(30.0, rel=0.02)
        assert rate_od == pytest.approx(25.0, rel=0.02)
        o = [m for m in msgs if m.get_type() == "ODOMETRY"][-1]
        assert (o.frame_id, o.child_frame_id) == (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD)
        assert (await client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, odo, -1)).result == 0
        await asyncio.sleep(0.1)
        client.drain()
        await asyncio.sleep(0.2)
        assert not [m for m in client.drain() if m.get_type() == "ODOMETRY"]
        client.send(M.MAVLink_command_long_message(1, 1, M.MAV_CMD_GET_MESSAGE_INTERVAL, 0, lpn,
                                                   0, 0, 0, 0, 0, 0))
        mi = await client.recv_match("MESSAGE_INTERVAL")
        assert mi.interval_us == 33333
    finally:
        await stub.stop()
        client.close()


async def test_request_message_timesync_and_params():
    stub, client = await _pair()
    try:
        ack = await client.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert ack.result == 0
        av = await client.recv_match("AUTOPILOT_VERSION")
        assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
        assert av.flight_sw_version >> 24 == 1
        await client.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION)
        home = await client.recv_match("HOME_POSITION")
        assert home.latitude == 473977420
        assert (await client.command(M.MAV_CMD_REQUEST_MESSAGE, 395)).result == M.MAV_RESULT_UNSUPPORTED
        client.send(M.MAVLink_timesync_message(0, 123456789))
        ts = await client.recv_match("TIMESYNC")
        assert ts.ts1 == 123456789 and ts.tc1 > 0
        client.send(M.MAVLink_param_request_list_message(1, 1))
        await asyncio.sleep(0.2)
        values = {m.param_id: m for m in client.drain() if m.get_type() == "PARAM_VALUE"}
        assert len(values) == values["MIS_TAKEOFF_ALT"].param_count
        assert values["MIS_TAKEOFF_ALT"].param_value == pytest.approx(2.5)
        hitl = values["SYS_HITL"]
        assert hitl.param_type == M.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", hitl.param_value))[0] == 0
        client.send(M.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 2.0, M.MAV_PARAM_TYPE_REAL32))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "COM_OF_LOSS_T")
        assert pv.param_value == pytest.approx(2.0) and stub.sim.autopilot.loss_s == 2.0
        client.send(M.MAVLink_param_request_read_message(1, 1, b"MPC_LAND_SPEED", -1))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "MPC_LAND_SPEED")
        assert pv.param_value == pytest.approx(0.7)
    finally:
        await stub.stop()
        client.close()


async def test_ground_truth_log_agrees_with_telemetry(tmp_path):
    import numpy as np
    log = tmp_path / "truth.npz"
    stub, client = await _pair(log_path=log)
    try:
        await _takeoff(stub, client)
        await asyncio.sleep(0.1)
        msgs = [m for m in client.drain() + client.received if m.get_type() == "LOCAL_POSITION_NED"]
    finally:
        await stub.stop()
        client.close()
    data = np.load(log)
    t = data["t"]
    assert np.allclose(np.diff(t), 0.01, atol=0.0041)   # 100 Hz on the 250 Hz physics grid
    assert data["counters_setpoints"] == 0
    checked = 0
    for m in {m.time_boot_ms: m for m in msgs}.values():
        i = np.argmin(abs(t - m.time_boot_ms / 1e3))
        if abs(t[i] - m.time_boot_ms / 1e3) < 1e-6:
            assert m.z == pytest.approx(data["d"][i], abs=1e-5)
            assert m.vz == pytest.approx(data["vd"][i], abs=1e-5)
            checked += 1
    assert checked > 20
    assert data["d"].min() < -2.0 and data["armed"].max() == 1.0


async def test_position_target_local_ned_is_flown():
    stub, client = await _pair()
    try:
        await _takeoff(stub, client)

        def target():
            client.send(M.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b100111111000, 1.0, 2.0, -3.0,
                0, 0, 0, 0, 0, 0, 0, 0))
        t_end = stub.time_s + 0.3
        while stub.time_s < t_end:
            target()
            await asyncio.sleep(0.001)
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)).result == 0
        t_end = stub.time_s + 8.0
        while stub.time_s < t_end:
            target()
            await asyncio.sleep(0.001)
        n, e, d = stub.ground_truth()["position_ned"]
        assert (n, e, d) == pytest.approx((1.0, 2.0, -3.0), abs=0.15)
        lp = await client.recv_match("LOCAL_POSITION_NED", lambda m: m.time_boot_ms >= t_end * 1000 - 100)
        assert (lp.x, lp.y, lp.z) == pytest.approx((1.0, 2.0, -3.0), abs=0.2)
    finally:
        await stub.stop()
        client.close()
