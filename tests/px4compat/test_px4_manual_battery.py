"""MANUAL_CONTROL in POSCTL / ALTCTL, manual control loss, and battery drain (pymavlink)."""

from __future__ import annotations

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.battery import Battery
from sitl_stub.config import sim_config_from_dict
from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(120)


async def _pair(**kw):
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, **kw).start()
    client.target = ("127.0.0.1", stub.port)
    client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    return stub, client


async def _sticks(client, stub, seconds, x=0, y=0, z=500, r=0):
    """MANUAL_CONTROL every ~20 ms of wall time for ``seconds`` of sim time."""
    t_end = stub.time_s + seconds
    while stub.time_s < t_end:
        client.send(M.MAVLink_manual_control_message(1, x, y, z, r, 0))
        await asyncio.sleep(0.02)


async def test_posctl_sticks_fly_and_centred_sticks_hold_then_manual_loss_returns():
    stub, client = await _pair(speed=2.0)     # sticks every 20 ms wall << COM_RC_LOSS_T
    try:
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 3, 0)).result == 0   # POSCTL
        await _sticks(client, stub, 3.0, z=1000)              # full throttle: climb at 3 m/s
        p = stub.ground_truth()["position_ned"]
        assert -p[2] > 4.0 and not stub.landed
        await _sticks(client, stub, 3.0)                       # centred: hold
        p0 = stub.ground_truth()["position_ned"]
        await _sticks(client, stub, 2.0)
        p1 = stub.ground_truth()["position_ned"]
        assert math.dist(p0, p1) < 0.3
        await _sticks(client, stub, 5.0, x=300)                # 0.3 forward: 3 m/s north
        v = stub.ground_truth()["velocity_ned"]
        assert 2.0 < v[0] <= 3.2 and abs(v[1]) < 0.5     # stub: drag, slow velocity I term
        assert stub.mode == "POSCTL"
        # Sticks stop: after COM_RC_LOSS_T the NAV_RCL_ACT failsafe (2 = Return) runs.
        assert await stub.wait_until(lambda s: s.mode == "AUTO.RTL", 5)
        txt = await client.recv_match("STATUSTEXT", lambda m: "manual control lost" in m.text)
        assert txt.severity == 3
    finally:
        await stub.stop()
        client.close()


async def test_altctl_throttle_climbs_and_holds_altitude():
    stub, client = await _pair(speed=2.0)
    try:
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_DO_SET_MODE, 1, 2, 0)).result == 0   # ALTCTL
        await _sticks(client, stub, 2.0, z=800)
        await _sticks(client, stub, 2.0)
        alt0 = -stub.ground_truth()["position_ned"][2]
        await _sticks(client, stub, 3.0)
        alt1 = -stub.ground_truth()["position_ned"][2]
        assert alt0 > 1.5 and abs(alt1 - alt0) < 0.2 and stub.mode == "ALTCTL"
    finally:
        await stub.stop()
        client.close()


def test_battery_model_integrates_current_in_sim_time():
    b = Battery(1000.0, 4, full_current_a=40.0, idle_current_a=0.5)
    for _ in range(3600):
        b.update(1.0, [0.25] * 4, True)                       # one hour at quarter throttle
    expected_a = 0.5 + 40.0 * 0.25 ** 1.5
    assert b.current_a == pytest.approx(expected_a)
    assert b.consumed_mah == pytest.approx(expected_a * 1000.0)
    assert b.remaining == 0.0 and b.cell_voltage() < 3.6


async def test_battery_status_drains_with_a_small_configured_capacity():
    cfg = sim_config_from_dict({"vehicle": {"battery_capacity_mah": 100.0}})
    stub, client = await _pair(config=cfg, speed=40.0)
    try:
        first = await client.recv_match("BATTERY_STATUS")
        assert first.battery_remaining == 100
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == 0
        await asyncio.sleep(20.0 / stub.speed)
        client.drain()
        client.pending.clear()
        later = await client.recv_match("BATTERY_STATUS")
        assert later.current_consumed > 20 and later.battery_remaining < 80
        assert later.current_battery > 100                    # > 1 A while hovering (cA)
        assert later.voltages[0] < first.voltages[0]
        sys_status = await client.recv_match("SYS_STATUS")
        assert sys_status.battery_remaining <= later.battery_remaining + 2
    finally:
        await stub.stop()
        client.close()
