"""PX4 behaviour over raw pymavlink: parameters, the mission protocol, MAVProxy-style sequences."""

from __future__ import annotations

import asyncio
import math
import struct

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.params import PX4_PARAMS
from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(120)

HOME = (47.397742, 8.545594, 488.0)
MISSION_MODE = (4 << 16) | (4 << 24)


async def _pair(**kw):
    client = RawClient()
    kw.setdefault("speed", 30.0)
    stub = await StubServer(bind_port=0, remote=client.addr, **kw).start()
    client.target = ("127.0.0.1", stub.port)
    client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    return stub, client


def _as_int(pv) -> int:
    return struct.unpack("<i", struct.pack("<f", pv.param_value))[0]


def _wp(seq, north, east, alt, cmd=M.MAV_CMD_NAV_WAYPOINT, p2=1.0):
    lat = HOME[0] + math.degrees(north / 6371000.0)
    lon = HOME[1] + math.degrees(east / (6371000.0 * math.cos(math.radians(HOME[0]))))
    return M.MAVLink_mission_item_int_message(
        1, 1, seq, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1, 0.0, p2, 0.0, math.nan,
        int(round(lat * 1e7)), int(round(lon * 1e7)), alt, 0)


async def _upload(client, items):
    client.send(M.MAVLink_mission_count_message(1, 1, len(items), 0))
    for _ in items:
        req = await client.recv_match("MISSION_REQUEST_INT")
        client.send(items[req.seq])
    return await client.recv_match("MISSION_ACK")


async def test_param_list_is_complete_typed_and_writes_stick():
    stub, client = await _pair()
    try:
        client.send(M.MAVLink_param_request_list_message(1, 1))
        await asyncio.sleep(0.5)
        values = {m.param_id: m for m in client.drain() if m.get_type() == "PARAM_VALUE"}
        assert len(values) == len(PX4_PARAMS) == values["RTL_RETURN_ALT"].param_count
        assert sorted(m.param_index for m in values.values()) == list(range(len(PX4_PARAMS)))
        for name in ("RTL_RETURN_ALT", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "MPC_ACC_HOR",
                     "MPC_TILTMAX_AIR", "COM_OF_LOSS_T", "NAV_ACC_RAD", "MC_ROLL_P"):
            assert values[name].param_type == M.MAV_PARAM_TYPE_REAL32, name
        for name in ("SYS_AUTOSTART", "COM_OBL_RC_ACT", "NAV_RCL_ACT", "MAV_SYS_ID",
                     "COM_DL_LOSS_T", "GF_ACTION"):
            assert values[name].param_type == M.MAV_PARAM_TYPE_INT32, name
        # PX4's metadata: COM_DL_LOSS_T int32 10 s, GF_ACTION 2 (Hold), LNDMC_Z_VEL_MAX 0.25
        assert (_as_int(values["COM_DL_LOSS_T"]), _as_int(values["GF_ACTION"])) == (10, 2)
        assert values["LNDMC_Z_VEL_MAX"].param_value == pytest.approx(0.25)
        assert values["RTL_RETURN_ALT"].param_value == pytest.approx(60.0)
        assert values["NAV_ACC_RAD"].param_value == pytest.approx(10.0)
        assert _as_int(values["SYS_AUTOSTART"]) == 10040
        # A write is echoed with the NEW value and a later read returns it (MC_ROLL_P timed out).
        client.send(M.MAVLink_param_set_message(1, 1, b"MC_ROLL_P", 5.25, M.MAV_PARAM_TYPE_REAL32))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "MC_ROLL_P")
        assert pv.param_value == pytest.approx(5.25)
        client.send(M.MAVLink_param_request_read_message(1, 1, b"MC_ROLL_P", -1))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "MC_ROLL_P")
        assert pv.param_value == pytest.approx(5.25)
        raw = struct.unpack("<f", struct.pack("<i", 3))[0]
        client.send(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", raw,
                                                M.MAV_PARAM_TYPE_INT32))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "COM_OBL_RC_ACT")
        assert _as_int(pv) == 3 and stub.params.get("COM_OBL_RC_ACT") == 3
        # A refused value (NaN) is echoed unchanged.
        client.send(M.MAVLink_param_set_message(1, 1, b"MC_ROLL_P", math.nan,
                                                M.MAV_PARAM_TYPE_REAL32))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "MC_ROLL_P")
        assert pv.param_value == pytest.approx(5.25)
        # By index, as QGroundControl re-requests missing ones.
        client.send(M.MAVLink_param_request_read_message(1, 1, b"", 0))
        pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_index == 0)
        assert pv.param_id == next(iter(PX4_PARAMS))
    finally:
        await stub.stop()
        client.close()


async def test_mission_round_trip_set_current_and_clear():
    stub, client = await _pair()
    try:
        items = [_wp(0, 0, 0, 5.0, M.MAV_CMD_NAV_TAKEOFF), _wp(1, 20, 0, 5.0),
                 _wp(2, 20, 15, 6.0), _wp(3, 0, 0, 0.0, M.MAV_CMD_NAV_LAND)]
        ack = await _upload(client, items)
        assert ack.type == M.MAV_MISSION_ACCEPTED
        client.send(M.MAVLink_mission_request_list_message(1, 1, 0))
        count = await client.recv_match("MISSION_COUNT")
        assert count.count == 4
        for seq in range(4):
            client.send(M.MAVLink_mission_request_int_message(1, 1, seq, 0))
            item = await client.recv_match("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s)
            sent = items[seq]
            assert (item.command, item.frame, item.x, item.y) == (sent.command, sent.frame,
                                                                  sent.x, sent.y)
            assert item.z == pytest.approx(sent.z)
        client.send(M.MAVLink_mission_ack_message(1, 1, 0, 0))
        client.send(M.MAVLink_mission_set_current_message(1, 1, 2))
        cur = await client.recv_match("MISSION_CURRENT", lambda m: m.seq == 2)
        assert cur.total == 4
        client.send(M.MAVLink_mission_clear_all_message(1, 1, 0))
        ack = await client.recv_match("MISSION_ACK")
        assert ack.type == M.MAV_MISSION_ACCEPTED
        client.send(M.MAVLink_mission_request_list_message(1, 1, 0))
        assert (await client.recv_match("MISSION_COUNT")).count == 0
        # AUTO.MISSION without a mission is refused, as PX4 does.
        ack = await client.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4)
        assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
    finally:
        await stub.stop()
        client.close()


async def test_mission_flown_in_auto_mission_reports_items_reached_and_lands():
    stub, client = await _pair(speed=60.0)
    try:
        items = [_wp(0, 0, 0, 4.0, M.MAV_CMD_NAV_TAKEOFF), _wp(1, 12, 0, 4.0),
                 _wp(2, 12, 10, 5.0), _wp(3, 0, 0, 0.0, M.MAV_CMD_NAV_LAND)]
        assert (await _upload(client, items)).type == M.MAV_MISSION_ACCEPTED
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4)).result == 0
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        hb = await client.recv_match("HEARTBEAT", lambda m: m.custom_mode == MISSION_MODE)
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
        reached = []
        while len(reached) < 3:
            m = await client.recv_match("MISSION_ITEM_REACHED", timeout=20.0)
            reached.append(m.seq)
            if m.seq == 2:
                truth = stub.ground_truth()["position_ned"]
                assert math.hypot(truth[0] - 12, truth[1] - 10) < 1.0 + 0.5
                assert -truth[2] == pytest.approx(5.0, abs=0.8 + 0.2)
        assert reached == [0, 1, 2]
        assert await stub.wait_until(lambda s: s.landed, 30)
        m = await client.recv_match("MISSION_ITEM_REACHED", lambda m: m.seq == 3, timeout=10.0)
        truth = stub.ground_truth()["position_ned"]
        assert math.hypot(truth[0], truth[1]) < 1.0
        assert await stub.wait_until(lambda s: not s.armed, 10)   # COM_DISARM_LAND
    finally:
        await stub.stop()
        client.close()


async def test_mavproxy_style_sequence_arm_mode_takeoff_wp_list_rtl_ping_ftp():
    stub, client = await _pair(speed=40.0)
    try:
        # "param set RTL_RETURN_ALT 8", "arm throttle", "mode guided", "takeoff 5"
        client.send(M.MAVLink_param_set_message(1, 1, b"RTL_RETURN_ALT", 8.0,
                                                M.MAV_PARAM_TYPE_REAL32))
        await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "RTL_RETURN_ALT")
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 3)).result == 0
        # "takeoff 5": MAVProxy puts 5 in param7, which PX4 reads as AMSL, far below home:
        # PX4 >= 1.15 accepts, says "Already higher than takeoff altitude" and holds on the ground
        ack = await client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan,
                                   math.nan, 5.0)
        assert ack.result == 0
        txt = await client.recv_match("STATUSTEXT", lambda m: "Already higher" in m.text)
        assert txt.severity == M.MAV_SEVERITY_CRITICAL
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER", 5)
        assert stub.landed and stub.armed
        # takeoff without an altitude (NaN): MIS_TAKEOFF_ALT above home
        ack = await client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan,
                                   math.nan, math.nan)
        assert ack.result == 0
        txt = await client.recv_match("STATUSTEXT", lambda m: "default takeoff" in m.text)
        assert txt.severity == M.MAV_SEVERITY_INFO and "2.5 m" in txt.text
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed, 20)
        assert -stub.ground_truth()["position_ned"][2] == pytest.approx(2.5, abs=0.3)
        # "wp list" on an empty vehicle
        client.send(M.MAVLink_mission_request_list_message(1, 1, 0))
        assert (await client.recv_match("MISSION_COUNT")).count == 0
        # PING to all is echoed back to the sender
        client.send(M.MAVLink_ping_message(123456, 7, 0, 0))
        ping = await client.recv_match("PING")
        assert (ping.time_usec, ping.seq, ping.target_system) == (123456, 7, 255)
        # MAVLink FTP: answered at once with a NAK (MAVProxy then uses PARAM_REQUEST_LIST)
        payload = struct.pack("<HBBBBBBI", 1, 0, 4, 0, 0, 0, 0, 0) + b"@PARAM/param.pck"
        client.send(M.MAVLink_file_transfer_protocol_message(0, 1, 1, list(
            payload + bytes(251 - len(payload)))))
        ftp = await client.recv_match("FILE_TRANSFER_PROTOCOL", timeout=1.0)
        opcode, size, req = bytes(ftp.payload)[3], bytes(ftp.payload)[4], bytes(ftp.payload)[5]
        assert (opcode, size, req, bytes(ftp.payload)[12]) == (129, 1, 4, 10)
        # failure injection is refused unless SYS_FAILURE_EN = 1 (PX4)
        ack = await client.command(M.MAV_CMD_INJECT_FAILURE, M.FAILURE_UNIT_SENSOR_GPS, 1, 0)
        assert ack.result == M.MAV_RESULT_DENIED
        # "rtl": climb to RTL_RETURN_ALT, return, land
        assert (await client.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)).result == 0
        assert await stub.wait_until(
            lambda s: -s.ground_truth()["position_ned"][2] > 7.0, 20)
        assert await stub.wait_until(lambda s: s.landed, 40)
        p = stub.ground_truth()["position_ned"]
        assert math.hypot(p[0], p[1]) < 1.0 and stub.mode == "AUTO.RTL"
    finally:
        await stub.stop()
        client.close()


async def test_offboard_loss_holds_then_runs_com_obl_rc_act_return():
    stub, client = await _pair(speed=5.0)
    try:
        for name, value in (("COM_FAIL_ACT_T", 1.0), ("RTL_RETURN_ALT", 4.0)):
            client.send(M.MAVLink_param_set_message(1, 1, name.encode(), value,
                                                    M.MAV_PARAM_TYPE_REAL32))
            await client.recv_match("PARAM_VALUE", lambda m, n=name: m.param_id == n)
        raw = struct.unpack("<f", struct.pack("<i", 3))[0]          # 3 = Return
        client.send(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", raw,
                                                M.MAV_PARAM_TYPE_INT32))
        await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "COM_OBL_RC_ACT")
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == 0
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed, 20)
        # one position setpoint 3 m north, OFFBOARD, then silence
        client.send(M.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 3.0, 0.0, -2.5, 0, 0, 0, 0, 0, 0,
            0, 0))
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0)).result == 0
        t_off = stub.time_s
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER", 5)
        assert stub.time_s - t_off == pytest.approx(1.0, abs=0.3)       # COM_OF_LOSS_T
        t_hold = stub.time_s
        assert await stub.wait_until(lambda s: s.mode == "AUTO.RTL", 5)
        assert stub.time_s - t_hold == pytest.approx(1.0, abs=0.3)      # COM_FAIL_ACT_T
        await client.recv_match("STATUSTEXT", lambda m: "Failsafe: Return" in m.text)
        assert await stub.wait_until(lambda s: s.landed, 30)
        p = stub.ground_truth()["position_ned"]
        assert math.hypot(p[0], p[1]) < 1.0
    finally:
        await stub.stop()
        client.close()


async def test_mission_return_to_launch_item_hands_over_to_rtl():
    stub, client = await _pair(speed=60.0)
    try:
        client.send(M.MAVLink_param_set_message(1, 1, b"RTL_RETURN_ALT", 6.0,
                                                M.MAV_PARAM_TYPE_REAL32))
        await client.recv_match("PARAM_VALUE", lambda m: m.param_id == "RTL_RETURN_ALT")
        items = [_wp(0, 0, 0, 3.0, M.MAV_CMD_NAV_TAKEOFF), _wp(1, 10, 5, 3.0),
                 _wp(2, 0, 0, 0.0, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)]
        assert (await _upload(client, items)).type == M.MAV_MISSION_ACCEPTED
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_MISSION_START, 0, 0)).result == 0
        await client.recv_match("MISSION_ITEM_REACHED", lambda m: m.seq == 1, timeout=20.0)
        assert await stub.wait_until(lambda s: s.mode == "AUTO.RTL", 10)
        assert await stub.wait_until(lambda s: -s.ground_truth()["position_ned"][2] > 5.5, 10)
        assert await stub.wait_until(lambda s: s.landed, 30)
        p = stub.ground_truth()["position_ned"]
        assert math.hypot(p[0], p[1]) < 1.0
    finally:
        await stub.stop()
        client.close()


async def test_mission_flies_at_mpc_xy_cruise_and_do_change_speed():
    stub, client = await _pair(speed=60.0)
    try:
        speed_item = M.MAVLink_mission_item_int_message(
            1, 1, 2, M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 0, 1, 1.0, 2.0, -1.0, 0.0,
            0, 0, math.nan, 0)
        items = [_wp(0, 0, 0, 3.0, M.MAV_CMD_NAV_TAKEOFF), _wp(1, 30, 0, 3.0), speed_item,
                 _wp(3, 30, 20, 3.0)]
        assert (await _upload(client, items)).type == M.MAV_MISSION_ACCEPTED
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_MISSION_START, 0, 0)).result == 0
        assert await stub.wait_until(lambda s: s.ground_truth()["position_ned"][0] > 10, 20)
        fast = [], []
        while stub.sim.autopilot.nav.current < 4:
            v = stub.ground_truth()["velocity_ned"]
            leg = 0 if stub.sim.autopilot.nav.current <= 1 else 1
            fast[leg].append(math.hypot(v[0], v[1]))
            await asyncio.sleep(0.002)
        # limited to MPC_XY_CRUISE (5), then to 2 m/s (the stub's velocity loop runs ~10 % slow
        # under its 1 N/(m/s) drag, so the lower bounds are loose)
        assert 3.8 < max(fast[0]) <= 5.2
        assert 1.5 < max(fast[1][len(fast[1]) // 2:]) <= 2.2
    finally:
        await stub.stop()
        client.close()
