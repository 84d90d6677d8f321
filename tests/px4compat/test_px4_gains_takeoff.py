"""Controller-gain parameters written over MAVLink feed the running inner loop (range-checked
against PX4's metadata), and NAV_TAKEOFF follows PX4 v1.15's navigator (takeoff.cpp)."""

from __future__ import annotations

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(120)
HOME_ALT = 488.0


async def _pair(speed: float):
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=speed).start()
    client.target = ("127.0.0.1", stub.port)
    client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    return stub, client


async def _set(client, name: str, value: float) -> float:
    """PARAM_SET a REAL32; the echoed value."""
    client.send(M.MAVLink_param_set_message(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
    pv = await client.recv_match("PARAM_VALUE", lambda m: m.param_id == name)
    return pv.param_value


async def _airborne(stub, client):
    assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
    assert (await client.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == 0
    assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed, 30)


def _roll(q) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))


async def _roll_rise_time(stub, client, target: dict, step_deg: float = 10.0) -> float:
    """10-90 % rise time (s, sim) of a roll step flown in OFFBOARD, from 250 Hz ATTITUDE."""
    level = [1.0, 0.0, 0.0, 0.0]
    target["q"] = level
    await stub.wait_until(lambda s: False, 0.6)          # settle level
    h = math.radians(step_deg) / 2.0
    client.pending.clear()
    client.drain()
    target["q"] = [math.cos(h), math.sin(h), 0.0, 0.0]
    t_end = stub.time_s + 3.0
    samples = []
    while stub.time_s < t_end:
        m = await client.recv_match("ATTITUDE", timeout=5.0)
        samples.append((m.time_boot_ms / 1000.0, m.roll))
    target["q"] = level
    final = math.radians(step_deg)
    t10 = next(t for t, r in samples if r >= 0.1 * final)
    t90 = next(t for t, r in samples if r >= 0.9 * final)
    return t90 - t10


async def test_mc_roll_p_written_over_mavlink_slows_the_attitude_response():
    stub, client = await _pair(speed=2.0)
    target = {"q": [1.0, 0.0, 0.0, 0.0]}

    async def stream():
        while True:
            client.send(M.MAVLink_set_attitude_target_message(
                0, 1, 1, 7, target["q"], 0.0, 0.0, 0.0, stub.sim.hover))
            await asyncio.sleep(0.01)
    streamer = None
    try:
        await _airborne(stub, client)
        assert (await client.command(M.MAV_CMD_SET_MESSAGE_INTERVAL,
                                     M.MAVLINK_MSG_ID_ATTITUDE, 4000)).result == 0
        streamer = asyncio.create_task(stream())
        await asyncio.sleep(0.1)
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6, 0)).result == 0
        fast = await _roll_rise_time(stub, client, target)
        assert await _set(client, "MC_ROLL_P", 2.0) == pytest.approx(2.0)
        assert stub.sim.att.gain[0] == pytest.approx(2.0)
        slow = await _roll_rise_time(stub, client, target)
        print(f"\n10 deg roll step rise (10-90 %): MC_ROLL_P 6.5 -> {fast * 1000:.0f} ms, "
              f"2.0 -> {slow * 1000:.0f} ms")
        assert slow > 2.0 * fast
        # out of PX4's range (0..12): refused, the echo carries the value kept
        assert await _set(client, "MC_ROLL_P", 15.0) == pytest.approx(2.0)
        assert stub.sim.att.gain[0] == pytest.approx(2.0)
    finally:
        if streamer is not None:
            streamer.cancel()
        await stub.stop()
        client.close()


async def test_mpc_xy_vel_max_written_limits_a_reposition_and_ranges_are_px4s():
    stub, client = await _pair(speed=20.0)
    try:
        await _airborne(stub, client)
        assert await _set(client, "MPC_XY_VEL_MAX", 2.0) == pytest.approx(2.0)
        assert await _set(client, "MPC_TILTMAX_AIR", 10.0) == pytest.approx(45.0)   # min 20
        assert await _set(client, "MPC_XY_P", -1.0) == pytest.approx(0.95)          # min 0
        assert await _set(client, "MC_ROLLRATE_K", 0.5) == pytest.approx(0.5)
        assert stub.sim.rate.kp[0] == pytest.approx(0.5 * 0.15)
        lat = 47.397742 + math.degrees(40.0 / 6371000.0)
        client.send(M.MAVLink_command_int_message(
            1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, math.nan,
            int(round(lat * 1e7)), int(round(8.545594 * 1e7)), HOME_ALT + 2.5))
        await client.recv_match("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_REPOSITION)
        top = 0.0
        while stub.ground_truth()["position_ned"][0] < 30.0:
            v = stub.ground_truth()["velocity_ned"]
            top = max(top, math.hypot(v[0], v[1]))
            await asyncio.sleep(0.005)
        assert 1.6 < top <= 2.1
    finally:
        await stub.stop()
        client.close()


async def _reposition_north(stub, client, north_m: float):
    lat = 47.397742 + math.degrees(north_m / 6371000.0)
    client.send(M.MAVLink_command_int_message(
        1, 1, M.MAV_FRAME_GLOBAL, M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 0, 0, math.nan,
        int(round(lat * 1e7)), int(round(8.545594 * 1e7)), HOME_ALT + 2.5))
    ack = await client.recv_match("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_REPOSITION)
    assert ack.result == M.MAV_RESULT_ACCEPTED


async def _time_to_speed(stub, speed: float) -> float:
    t0 = stub.time_s
    assert await stub.wait_until(lambda s: math.hypot(*s.ground_truth()["velocity_ned"][:2])
                                 >= speed, 20, poll_s=0.002)
    return stub.time_s - t0


async def test_mpc_acc_hor_written_sets_how_fast_a_reposition_accelerates():
    stub, client = await _pair(speed=10.0)
    try:
        await _airborne(stub, client)
        assert await _set(client, "MPC_ACC_HOR", 2.0) == pytest.approx(2.0)
        assert await _set(client, "MPC_ACC_HOR", 1.0) == pytest.approx(2.0)     # PX4 min 2
        await _reposition_north(stub, client, 60.0)
        slow = await _time_to_speed(stub, 4.0)
        await _reposition_north(stub, client, stub.ground_truth()["position_ned"][0])
        assert await stub.wait_until(
            lambda s: math.hypot(*s.ground_truth()["velocity_ned"][:2]) < 0.2, 30)
        assert await _set(client, "MPC_ACC_HOR", 8.0) == pytest.approx(8.0)
        await _reposition_north(stub, client, stub.ground_truth()["position_ned"][0] + 60.0)
        fast = await _time_to_speed(stub, 4.0)
        print(f"\nreposition 0 -> 4 m/s: MPC_ACC_HOR 2 -> {slow:.2f} s, 8 -> {fast:.2f} s")
        assert slow >= 1.9 and slow > 1.6 * fast
    finally:
        await stub.stop()
        client.close()


async def _takeoff(client, alt_amsl: float):
    ack = await client.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                               alt_amsl)
    assert ack.result == M.MAV_RESULT_ACCEPTED


async def test_takeoff_targets_as_px4_1_15_flies_them():
    stub, client = await _pair(speed=20.0)
    try:
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        # below MIS_TAKEOFF_ALT (2.5 m) is flown as asked, not raised (PX4 >= 1.15)
        await _takeoff(client, HOME_ALT + 1.2)
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed, 20)
        await asyncio.sleep(0.2)
        assert -stub.ground_truth()["position_ned"][2] == pytest.approx(1.2, abs=0.15)
        # a target below the current altitude: kept where it is, with PX4's critical message
        await _takeoff(client, HOME_ALT + 0.5)
        txt = await client.recv_match("STATUSTEXT", lambda m: "Already higher" in m.text)
        assert txt.severity == M.MAV_SEVERITY_CRITICAL
        await asyncio.sleep(0.3)
        assert -stub.ground_truth()["position_ned"][2] == pytest.approx(1.2, abs=0.15)
        # NaN in the air: MIS_TAKEOFF_ALT above the current altitude
        await _takeoff(client, math.nan)
        txt = await client.recv_match("STATUSTEXT", lambda m: "default takeoff" in m.text)
        assert txt.severity == M.MAV_SEVERITY_INFO
        assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER", 20)
        await asyncio.sleep(0.3)
        assert -stub.ground_truth()["position_ned"][2] == pytest.approx(1.2 + 2.5, abs=0.2)
    finally:
        await stub.stop()
        client.close()
