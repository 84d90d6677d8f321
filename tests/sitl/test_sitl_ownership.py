"""Vehicle ownership (issue 14): while armed, only the source that armed the vehicle (or put it
into OFFBOARD) may change its state; a force-disarm is accepted from anyone."""

from __future__ import annotations

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)

ARM = M.MAV_CMD_COMPONENT_ARM_DISARM
DENIED, ACCEPTED = M.MAV_RESULT_DENIED, M.MAV_RESULT_ACCEPTED
POSCTL = (1, 3)           # DO_SET_MODE param1 (custom mode enabled), main mode 3


async def _stub_and(*clients, speed=20.0):
    stub = await StubServer(bind_port=0, remote=clients[0].addr, speed=speed).start()
    for c in clients:
        c.target = ("127.0.0.1", stub.port)
        c.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    return stub


def _att(client, thrust=0.5):
    client.send(M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0.0,
                                                      0.0, 0.0, thrust))


async def _stream(client, stub, seconds, thrust=0.5):
    t_end = stub.time_s + seconds
    while stub.time_s < t_end:
        _att(client, thrust)
        await asyncio.sleep(0.02 / stub.speed)


async def _denied(client, command, *params):
    ack = await client.command(command, *params)
    assert ack.result == DENIED, ack
    text = await client.recv_match("STATUSTEXT", lambda m: "controlled by" in m.text)
    assert text.severity == M.MAV_SEVERITY_WARNING
    return text.text


async def test_second_system_refused_while_armed_read_only_allowed_free_after_disarm():
    first, second = RawClient(255, 190), RawClient(254, 190)
    stub = await _stub_and(first, second)
    try:
        assert (await first.command(ARM, 1)).result == ACCEPTED
        assert stub.ownership.controller == (255, 190, first.addr)
        text = await _denied(second, ARM, 0)
        assert text == "vehicle controlled by system 255 component 190"
        await _denied(second, ARM, 1)
        await _denied(second, M.MAV_CMD_DO_SET_MODE, *POSCTL)
        await _denied(second, M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)
        await _denied(second, M.MAV_CMD_NAV_LAND)
        await _denied(second, M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        await _denied(second, M.MAV_CMD_MISSION_START)
        await _denied(second, M.MAV_CMD_DO_REPOSITION, -1, 0, 0, math.nan, math.nan, math.nan, 10)
        assert stub.armed and stub.mode == "AUTO.LOITER"
        assert stub.counters["other_controller_commands"] == 8
        # read-only traffic stays open: message requests, parameter reads, pings
        ack = await second.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        assert ack.result == ACCEPTED
        await second.recv_match("AUTOPILOT_VERSION")
        second.send(M.MAVLink_param_request_read_message(1, 1, b"COM_OF_LOSS_T", -1))
        await second.recv_match("PARAM_VALUE", lambda m: m.param_id.startswith("COM_OF_LOSS"))
        second.send(M.MAVLink_mission_request_list_message(1, 1, 0))
        await second.recv_match("MISSION_COUNT")
        # the controller itself keeps full control; once disarmed, control is free again
        assert (await first.command(M.MAV_CMD_DO_SET_MODE, *POSCTL)).result == ACCEPTED
        assert (await first.command(ARM, 0)).result == ACCEPTED
        assert not stub.armed and stub.ownership.controller is None
        assert (await second.command(ARM, 1)).result == ACCEPTED
        assert stub.ownership.controller == (254, 190, second.addr)
        await _denied(first, ARM, 0)
        assert stub.armed
    finally:
        await stub.stop()
        first.close()
        second.close()


async def test_same_system_from_another_address_or_component_is_another_source():
    first, twin, other_comp = RawClient(255, 190), RawClient(255, 190), RawClient(255, 191)
    stub = await _stub_and(first, twin, other_comp)
    try:
        assert (await first.command(ARM, 1)).result == ACCEPTED
        await _denied(twin, ARM, 0)
        await _denied(other_comp, M.MAV_CMD_DO_SET_MODE, *POSCTL)
        assert stub.armed
        assert (await first.command(ARM, 0)).result == ACCEPTED
        assert (await twin.command(ARM, 1)).result == ACCEPTED
    finally:
        await stub.stop()
        for c in (first, twin, other_comp):
            c.close()


async def test_offboard_setpoints_of_another_source_are_dropped_and_counted():
    first, second = RawClient(255, 190), RawClient(254, 190)
    stub = await _stub_and(first, second, speed=1.0)   # within COM_OF_LOSS_T of wall time
    try:
        await _stream(first, stub, 0.3, thrust=0.5)
        assert (await first.command(M.MAV_CMD_DO_SET_MODE, 1, 6)).result == ACCEPTED
        assert (await first.command(ARM, 1)).result == ACCEPTED
        assert stub.mode == "OFFBOARD" and stub.ownership.controller[:2] == (255, 190)
        before = stub.counters["setpoints"]
        for _ in range(5):
            _att(second, thrust=0.9)
            await asyncio.sleep(0.01)
        assert await stub.wait_until(lambda s: s.counters["other_controller"] == 5, 5)
        assert stub.counters["setpoints"] == before
        assert stub.sim.autopilot.setpoint.thrust == pytest.approx(0.5)
        await _denied(second, M.MAV_CMD_DO_SET_MODE, *POSCTL)
        assert stub.mode == "OFFBOARD"
        # the controller's own setpoints still count
        _att(first, thrust=0.5)
        assert await stub.wait_until(lambda s: s.counters["setpoints"] == before + 1, 5)
        assert (await first.command(ARM, 0)).result == ACCEPTED
        _att(second, thrust=0.4)
        assert await stub.wait_until(lambda s: s.counters["setpoints"] == before + 2, 5)
        assert stub.counters["other_controller"] == 5
    finally:
        await stub.stop()
        first.close()
        second.close()


async def test_force_disarm_is_accepted_from_anyone_in_the_air():
    first, second = RawClient(255, 190), RawClient(254, 190)
    stub = await _stub_and(first, second)
    try:
        assert (await first.command(ARM, 1)).result == ACCEPTED
        assert (await first.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == ACCEPTED
        assert await stub.wait_until(lambda s: not s.landed, 10)
        await _denied(second, ARM, 0)            # a plain disarm from another source: denied
        assert stub.armed
        ack = await second.command(ARM, 0, 21196)
        assert ack.result == ACCEPTED
        assert not stub.armed and stub.ownership.controller is None
    finally:
        await stub.stop()
        first.close()
        second.close()
