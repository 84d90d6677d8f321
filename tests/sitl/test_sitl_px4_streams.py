"""PX4 behaviour over raw pymavlink: ATTITUDE_TARGET / POSITION_TARGET_LOCAL_NED streams, the
frame's MPC_THR_HOVER, PX4's offboardCheck start rule, the mission list download."""

from __future__ import annotations

import asyncio
import math
import struct

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.airframes import load_airframe
from sitl_stub.config import load_sim_config
from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(120)

OFFBOARD = 6 << 16


async def _pair(config=None, **kw):
    client = RawClient()
    kw.setdefault("speed", 20.0)
    stub = await StubServer(config, bind_port=0, remote=client.addr, **kw).start()
    client.target = ("127.0.0.1", stub.port)
    client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    return stub, client


def _hover_from_yaml(name: str) -> float:
    v = load_airframe(name).sections["vehicle"]
    return v["mass_kg"] * 9.81 / (4.0 * v["max_thrust_n"])


async def _read_param(client, name: str):
    client.send(M.MAVLink_param_request_read_message(1, 1, name.encode(), -1))
    return await client.recv_match("PARAM_VALUE", lambda m: m.param_id == name)


async def _takeoff(stub, client):
    assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
    assert (await client.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == 0
    assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed, 20)


@pytest.mark.parametrize("name", ["sih_quadx", "racer_5in", "micro_3in", "cine_7in", "x500",
                                  "heavy_lift"])
async def test_mpc_thr_hover_read_over_mavlink_is_the_frames_hover(name):
    stub, client = await _pair(load_sim_config(airframe=name))
    try:
        p = await _read_param(client, "MPC_THR_HOVER")
        assert p.param_type == M.MAV_PARAM_TYPE_REAL32
        assert p.param_value == pytest.approx(_hover_from_yaml(name), abs=0.02)
        hte = await _read_param(client, "MPC_USE_HTE")
        assert hte.param_type == M.MAV_PARAM_TYPE_INT32
        assert struct.unpack("<i", struct.pack("<f", hte.param_value))[0] == 0
    finally:
        await stub.stop()
        client.close()


@pytest.mark.parametrize("name", ["racer_5in", "heavy_lift"])
async def test_attitude_target_streams_the_hover_thrust_in_hold_and_the_echo_in_offboard(name):
    stub, client = await _pair(load_sim_config(airframe=name))
    hover = _hover_from_yaml(name)
    try:
        await _takeoff(stub, client)
        t_settled = stub.time_s + 3.0
        assert await stub.wait_until(lambda s: s.time_s > t_settled, 10)
        client.pending.clear()
        client.drain()
        targets = []
        while len(targets) < 21:
            targets.append(await client.recv_match("ATTITUDE_TARGET"))
        span_s = (targets[-1].time_boot_ms - targets[0].time_boot_ms) / 1000.0
        assert 20 / span_s == pytest.approx(10.0, rel=0.05)          # PX4 onboard rate
        assert all(abs(t.thrust - hover) < 0.02 for t in targets), [t.thrust for t in targets]
        assert all(abs(math.sqrt(sum(c * c for c in t.q)) - 1.0) < 1e-4 for t in targets)
        pos = await client.recv_match("POSITION_TARGET_LOCAL_NED")
        assert pos.coordinate_frame == M.MAV_FRAME_LOCAL_NED
        assert pos.z == pytest.approx(-2.5, abs=0.05) and not pos.type_mask & 7
        assert pos.type_mask & (8 | 16 | 32)      # hold: position only, no velocity setpoint
        # OFFBOARD attitude: the thrust sent is echoed, the position target is all ignored.
        for _ in range(3):
            client.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0, 0, 0], 0, 0,
                                                              0, hover + 0.01))
            await asyncio.sleep(0.01)
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)).result == 0
        for _ in range(20):
            client.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0, 0, 0], 0, 0,
                                                              0, hover + 0.01))
            await asyncio.sleep(0.02 / stub.speed)
        echo = await client.recv_match("ATTITUDE_TARGET",
                                       lambda m: abs(m.thrust - (hover + 0.01)) < 1e-6)
        assert echo.q[0] == pytest.approx(1.0)
        pos = await client.recv_match("POSITION_TARGET_LOCAL_NED", lambda m: m.type_mask & 7)
        assert pos.type_mask & 0x1FF == 0x1FF
    finally:
        await stub.stop()
        client.close()


async def test_offboard_starts_the_mavsdk_way_100_times_without_a_refusal():
    """One setpoint, then the mode command (MAVSDK's Offboard.start()), 100 times, each after
    the previous stream went stale; PX4's offboardCheck accepts every one."""
    stub, client = await _pair(speed=50.0)
    ap = stub.sim.autopilot
    try:
        await _takeoff(stub, client)
        refusals = 0
        for i in range(100):
            assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 3)).result == 0   # POSCTL
            if i % 10 == 0:  # now and then: the stream is stale (> COM_OF_LOSS_T), not merely slow
                last = ap.setpoint_times[1]
                assert await stub.wait_until(lambda s: s.time_s > last + 1.05, 5)
            client.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0, 0, 0], 0, 0,
                                                              0, stub.sim.hover))
            ack = await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)
            refusals += ack.result != 0
        assert refusals == 0
        assert stub.mode == "OFFBOARD"
        # Without a setpoint within COM_OF_LOSS_T the start is refused (as PX4).
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 3)).result == 0
        last = ap.setpoint_times[1]
        assert await stub.wait_until(lambda s: s.time_s > last + 1.05, 5)
        ack = await client.command(M.MAV_CMD_DO_SET_MODE, 1, 6)
        assert ack.result == M.MAV_RESULT_TEMPORARILY_REJECTED
    finally:
        await stub.stop()
        client.close()


async def test_mission_download_answers_an_empty_list():
    stub, client = await _pair()
    try:
        for mission_type in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE):
            client.send(M.MAVLink_mission_request_list_message(1, 1, mission_type))
            count = await client.recv_match("MISSION_COUNT")
            assert (count.count, count.mission_type) == (0, mission_type)
            assert (count.target_system, count.target_component) == (255, 190)
        assert stub.last_handler_error is None
        assert stub.counters["malformed"] == 0
        texts = [m.text for m in client.received if m.get_type() == "STATUSTEXT"]
        assert not any("error handling frame" in t for t in texts)
    finally:
        await stub.stop()
        client.close()
