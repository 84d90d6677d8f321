"""Every MAVSDK telemetry stream that PX4 SITL feeds gets data from the stub (MAVSDK 4.x)."""

from __future__ import annotations

import asyncio

import pytest

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from sitl_stub.server import StubServer
from sitl_helpers import free_udp_port

pytestmark = pytest.mark.timeout(180)

# MAVSDK subscriptions PX4 SITL feeds on its onboard link without RC, camera or range sensor
FED_BY_PX4 = ("position", "home", "in_air", "landed_state", "armed", "vtol_state",
              "attitude_quaternion", "attitude_euler", "attitude_angular_velocity_body",
              "velocity_ned", "gps_info", "raw_gps", "battery", "flight_mode", "health",
              "health_all_ok", "odometry", "position_velocity_ned", "fixedwing_metrics", "imu",
              "unix_epoch_time", "heading", "altitude")
OTHERS = ("rc_status", "status_text", "actuator_control_target", "actuator_output_status",
          "ground_truth", "scaled_imu", "raw_imu", "distance_sensor", "scaled_pressure", "wind")


async def _first(generator, timeout: float):
    """The first item of a MAVSDK subscription within ``timeout`` s, or None."""
    try:
        return await asyncio.wait_for(generator.__anext__(), timeout)
    except asyncio.TimeoutError:
        return None
    finally:
        await generator.aclose()


async def test_every_px4_fed_mavsdk_telemetry_stream_gets_data():
    port = free_udp_port()
    async with StubServer(bind_port=0, remote=("127.0.0.1", port), speed=1.0) as stub:
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=10.0)
            tel = TelemetryAsync(system)
            subscriptions = {n: getattr(tel, f"subscribe_{n}") for n in FED_BY_PX4 + OTHERS}
            results = await asyncio.gather(*(_first(sub(), 5.0)
                                             for sub in subscriptions.values()))
            got = {n for n, r in zip(subscriptions, results) if r is not None}
            print(f"\nMAVSDK telemetry subscriptions with data: {len(got)}/{len(subscriptions)}"
                  f"; PX4-fed without data: {sorted(set(FED_BY_PX4) - got)}; "
                  f"others with data: {sorted(got & set(OTHERS))}")
            assert set(FED_BY_PX4) <= got, sorted(set(FED_BY_PX4) - got)
