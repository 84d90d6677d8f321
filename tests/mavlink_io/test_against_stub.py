"""Both backends fly a short offboard hop against the real SITL stub (lockstep, loopback UDP).

Arm, stream attitude setpoints (one per pose, a simple altitude hold), OFFBOARD, climb to 1 m,
land, disarmed. This is the vehicle interface the mission uses, end to end; the stub is
imported as its in-process server API and not modified.
"""

from __future__ import annotations

import asyncio

import pytest

stub_server = pytest.importorskip("sitl_stub.server")
stub_config = pytest.importorskip("sitl_stub.config")

from companion.config import LinkConfig  # noqa: E402
from companion.mavlink_io import SigningConfig, open_vehicle  # noqa: E402

KEY = bytes(range(100, 132))


async def _hop(backend: str, signing: bool = False) -> dict:
    cfg = LinkConfig(backend=backend, command_timeout_s=0.5, connect_timeout_s=5.0)
    tx_setpoints = []
    vehicle = await open_vehicle(
        "udpin://127.0.0.1:0", cfg, signing=SigningConfig(KEY, 3) if signing else None,
        frame_observer=lambda d, t, f: tx_setpoints.append(t) if d == "tx" and f[7] == 82
        else None)
    port = vehicle.transport.local_address[1]
    result: dict = {}
    try:
        async with stub_server.StubServer(stub_config.SimConfig(), bind_port=0,
                                          remote=("127.0.0.1", port), speed=10.0,
                                          lockstep=True,
                                          signing_key=KEY if signing else None) as stub:
            await vehicle.connect()
            target_z = [0.0]
            last = []

            async def control():
                async for pose in vehicle.poses():
                    ez = target_z[0] - pose.position_ned[2]
                    thrust = min(0.9, max(0.1, 0.49 - 0.15 * ez + 0.1 * pose.velocity_ned[2]))
                    vehicle.send_attitude_target([1.0, 0.0, 0.0, 0.0], thrust,
                                                 time_s=pose.time_s)
                    last[:] = [pose]

            task = asyncio.create_task(control())
            try:
                await vehicle.arm()
                await vehicle.wait_for(lambda v: v.armed, 5.0, "armed")
                while not last:
                    await asyncio.sleep(0.01)
                await vehicle.set_mode("OFFBOARD")
                await vehicle.wait_for(lambda v: v.flight_mode == "OFFBOARD", 5.0, "OFFBOARD")
                target_z[0] = -1.0
                t0 = last[0].time_s
                while last[0].time_s - t0 < 3.0:
                    await asyncio.sleep(0.01)
                result["altitude"] = -last[0].position_ned[2]
                result["mode_in_flight"] = vehicle.flight_mode
                await vehicle.land()
            finally:
                task.cancel()
                await asyncio.gather(task, return_exceptions=True)
            await vehicle.wait_for(lambda v: v.landed_state == "ON_GROUND" and not v.armed,
                                   20.0, "landed and disarmed")
            result["stub"] = dict(stub.counters)
            result["drops"] = vehicle.drop_counts()
            result["setpoints_on_wire"] = len(tx_setpoints)
    finally:
        await vehicle.close()
    return result


@pytest.mark.timeout(60)
@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
async def test_offboard_hop(backend):
    r = await _hop(backend)
    assert r["mode_in_flight"] == "OFFBOARD"
    assert 0.8 < r["altitude"] < 1.2
    assert r["stub"]["setpoints"] > 100
    assert r["stub"]["nan_setpoint"] == 0 and r["stub"]["bad_setpoint"] == 0


@pytest.mark.timeout(60)
@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
async def test_signed_offboard_hop(backend):
    r = await _hop(backend, signing=True)
    assert 0.8 < r["altitude"] < 1.2
    assert r["stub"]["unsigned"] == 0 and r["stub"]["bad_signature"] == 0
    assert r["stub"]["replayed"] == 0
    assert r["drops"].get("unsigned", 0) == 0 and r["drops"].get("bad_signature", 0) == 0


@pytest.mark.timeout(60)
@pytest.mark.parametrize("backend", ["pymavlink", "mavsdk"])
async def test_takeoff_and_land(backend):
    cfg = LinkConfig(backend=backend, command_timeout_s=0.5, connect_timeout_s=5.0)
    vehicle = await open_vehicle("udpin://127.0.0.1:0", cfg)
    port = vehicle.transport.local_address[1]
    try:
        async with stub_server.StubServer(stub_config.SimConfig(), bind_port=0,
                                          remote=("127.0.0.1", port), speed=20.0):
            await vehicle.connect()
            await vehicle.next_pose(5.0)
            await asyncio.sleep(0.2)  # HOME_POSITION (pymavlink path: AMSL param7)
            await vehicle.arm()
            await vehicle.takeoff(1.5)
            await vehicle.wait_for(lambda v: v.pose is not None and -v.pose.position_ned[2] > 1.4,
                                   20.0, "climb to 1.5 m")
            assert -vehicle.pose.position_ned[2] < 1.7
            await vehicle.land()
            await vehicle.wait_for(lambda v: v.landed_state == "ON_GROUND" and not v.armed,
                                   20.0, "landed and disarmed")
    finally:
        await vehicle.close()
