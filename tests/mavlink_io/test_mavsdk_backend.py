"""The MAVSDK v4 backend (native core over our transport) against the fake PX4."""

from __future__ import annotations

import asyncio
import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("mavsdk")

from companion.mavlink_io import open_vehicle  # noqa: E402
from companion.mavlink_io.errors import CommandError  # noqa: E402
from companion.mavlink_io.signing import SigningConfig  # noqa: E402
from .fake_px4 import FakePX4  # noqa: E402

KEY = bytes(range(32))


async def _pair(link, key=None, **kw):
    config = dataclasses.replace(link, backend="mavsdk")
    frames = []
    vehicle = await open_vehicle("udpin://127.0.0.1:0", config,
                                 signing=SigningConfig(KEY, 2) if key else None,
                                 frame_observer=lambda d, t, f: frames.append(d))
    fake = await FakePX4.start(vehicle.transport.local_address[1], key=key, **kw)
    return vehicle, fake, frames


async def test_mavsdk_flow(fast_link):
    vehicle, fake, frames = await _pair(fast_link)
    try:
        assert vehicle.backend == "mavsdk"
        await vehicle.connect(timeout_s=5.0)
        assert vehicle.autopilot == (1, 1)
        fake.position = [1.0, 2.0, -3.0]
        pose = await vehicle.next_pose(3.0)
        pose2 = await vehicle.next_pose(3.0)
        assert pose2.time_s > pose.time_s
        np.testing.assert_allclose(pose2.position_ned, [1, 2, -3])
        np.testing.assert_allclose(pose2.velocity_ned, [0.1, 0.2, -0.3], rtol=1e-6)
        await vehicle.arm()
        await vehicle.wait_for(lambda v: v.armed, 3.0, "armed")
        q = [math.cos(0.05), 0.0, math.sin(0.05), 0.0]  # 5.7 deg pitch
        assert vehicle.send_attitude_target(q, 0.6)
        await vehicle.set_mode("OFFBOARD")
        await vehicle.wait_for(lambda v: v.flight_mode == "OFFBOARD", 3.0, "OFFBOARD")
        await asyncio.sleep(0.1)
        sat = fake.of_type("SET_ATTITUDE_TARGET")
        assert sat and sat[-1].thrust == pytest.approx(0.6)
        np.testing.assert_allclose(sat[-1].q, q, atol=1e-5)
        with pytest.raises(ValueError):
            vehicle.send_attitude_target([math.nan, 0, 0, 0], 0.5)
        await vehicle.set_mode("POSCTL")  # DO_SET_MODE through MavlinkDirect.send_command
        await vehicle.wait_for(lambda v: v.flight_mode == "POSCTL", 3.0, "POSCTL")
        await vehicle.hold()
        await vehicle.wait_for(lambda v: v.flight_mode == "AUTO.LOITER", 3.0, "hold")
        await vehicle.land()
        await vehicle.disarm()
        await vehicle.wait_for(lambda v: not v.armed, 3.0, "disarmed")
        assert vehicle.heartbeat_age() < 1.0
        assert "rx" in frames and "tx" in frames  # the .tlog hook sees MAVSDK's traffic
    finally:
        await vehicle.close()
        fake.close()


async def test_mavsdk_denied_maps_to_command_error(fast_link):
    vehicle, fake, _ = await _pair(fast_link)
    fake.behaviour[400] = "deny"
    fake.behaviour[176] = "deny"
    try:
        await vehicle.connect(timeout_s=5.0)
        with pytest.raises(CommandError) as err:
            await vehicle.arm()
        assert err.value.command == 400 and err.value.result == 2
        assert err.value.backend_result == "COMMAND_DENIED"
        with pytest.raises(CommandError) as err:
            await vehicle.set_mode("POSCTL")
        assert err.value.result == 2
    finally:
        await vehicle.close()
        fake.close()


async def test_mavsdk_signed_link(fast_link):
    vehicle, fake, _ = await _pair(fast_link, key=KEY)
    spoof = await FakePX4.start(vehicle.transport.local_address[1], stream_always=True)
    spoof.position = [50.0, 50.0, 50.0]
    try:
        await vehicle.connect(timeout_s=5.0)
        await vehicle.arm()
        assert fake.armed
        await vehicle.next_pose(3.0)
        await asyncio.sleep(0.3)
        assert vehicle.drop_counts()["unsigned"] > 0
        assert vehicle.pose.position_ned[0] != 50.0
        assert fake.mav.signing.goodsig_count > 0 and fake.mav.signing.badsig_count == 0
    finally:
        await vehicle.close()
        fake.close()
        spoof.close()
