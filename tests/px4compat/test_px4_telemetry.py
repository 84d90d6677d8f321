"""Every MAVSDK telemetry stream that PX4 SITL feeds gets data from the stub (MAVSDK 4.x)."""

from __future__ import annotations

import asyncio

import pytest

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

from sitl_stub.server import StubServer
from sitl_helpers import free_udp_port

pytestmark = pytest.mark.timeout(120)

# MAVSDK TelemetryAsync getters PX4 SITL (on the ground, no RC, no camera) answers
STREAMS = ("position", "home", "in_air", "landed_state", "armed", "attitude_quaternion",
           "attitude_euler", "attitude_angular_velocity_body", "velocity_ned", "gps_info",
           "raw_gps", "battery", "flight_mode", "health", "health_all_ok", "status_text",
           "odometry", "position_velocity_ned", "ground_truth", "fixedwing_metrics", "imu",
           "scaled_imu", "raw_imu", "unix_epoch_time", "heading", "altitude", "vtol_state")


async def test_every_px4_fed_mavsdk_telemetry_stream_gets_data():
    port = free_udp_port()
    async with StubServer(bind_port=0, remote=("127.0.0.1", port), speed=2.0) as stub:
        stub.set_interval("odometry", 1 / 30)      # PX4's onboard link sends it at 30 Hz
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=10.0)
            tel = TelemetryAsync(system)
            await tel.set_rate_imu(50.0)      # HIGHRES_IMU is on request in the stub
            await asyncio.sleep(3.0)
            fed, missing = [], []
            for name in STREAMS:
                getter = getattr(tel, name, None)
                if getter is None:
                    continue
                try:
                    value = await asyncio.wait_for(getter(), 2.0)
                except Exception:
                    value = None
                (fed if value is not None else missing).append(name)
            print(f"\nMAVSDK telemetry fed: {len(fed)}/{len(fed) + len(missing)}; "
                  f"missing: {missing}")
            assert "raw_gps" in fed and "gps_info" in fed and "odometry" in fed
            assert "altitude" in fed and "unix_epoch_time" in fed and "imu" in fed
            assert "fixedwing_metrics" in fed           # from VFR_HUD
            assert not missing, missing
