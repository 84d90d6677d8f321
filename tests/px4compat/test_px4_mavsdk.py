"""PX4 behaviour driven by MAVSDK-Python (4.x asyncio API), the way its examples use it."""

from __future__ import annotations

import asyncio
import math
import time

import pytest

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from mavsdk.plugins.mission import MissionItem, MissionPlan
from mavsdk.plugins.offboard import (Attitude, PositionNedYaw, VelocityBodyYawspeed,
                                      VelocityNedYaw)

from sitl_stub.server import StubServer
from sitl_helpers import free_udp_port

pytestmark = pytest.mark.timeout(180)
HOME = (47.397742, 8.545594)


async def _eventually(get, pred, timeout: float = 20.0):
    """Poll a MAVSDK getter until ``pred(value)``; returns the last value."""
    deadline = time.monotonic() + timeout
    value = None
    while time.monotonic() < deadline:
        try:
            value = await get()
        except Exception:  # no value received yet
            value = None
        if value is not None and pred(value):
            return value
        await asyncio.sleep(0.05)
    raise AssertionError(f"condition not met, last value {value!r}")


class _Session:
    """One stub and one MAVSDK ground station connected to it."""

    def __init__(self, speed: float):
        self.port = free_udp_port()
        self.stub = StubServer(bind_port=0, remote=("127.0.0.1", self.port), speed=speed)
        self.mavsdk = None

    async def __aenter__(self):
        await self.stub.start()
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        self.mavsdk = Mavsdk(cfg)
        await self.mavsdk.__aenter__()
        await self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        system = await self.mavsdk.first_autopilot(timeout_s=10.0)
        self.mavsdk_system = system
        self.tel, self.action = TelemetryAsync(system), ActionAsync(system)
        self.offboard, self.param = OffboardAsync(system), ParamAsync(system)
        self.mission = MissionAsync(system)
        await _eventually(self.tel.health_all_ok, lambda ok: ok is True)
        return self

    async def __aexit__(self, *exc):
        await self.mavsdk.__aexit__(*exc)
        await self.stub.stop()

    async def take_off(self, alt: float = 2.5):
        await self.action.arm()
        await self.action.takeoff()
        await _eventually(self.tel.position, lambda p: p.relative_altitude_m > alt - 0.3, 30)
        await _eventually(self.tel.flight_mode, lambda m: m == FlightMode.HOLD)


def _ned(s: _Session):
    return s.stub.ground_truth()["position_ned"]


async def test_mavsdk_parameters_read_and_written():
    async with _Session(speed=5.0) as s:
        # MAVSDK's own takeoff example reads RTL_RETURN_ALT through the action plugin.
        assert await s.action.get_return_to_launch_altitude() == pytest.approx(60.0)
        await s.action.set_return_to_launch_altitude(12.0)
        assert await s.param.get_param_float("RTL_RETURN_ALT") == pytest.approx(12.0)
        await s.param.set_param_float("MC_ROLL_P", 5.5)       # timed out before
        assert await s.param.get_param_float("MC_ROLL_P") == pytest.approx(5.5)
        await s.param.set_param_int("COM_OBL_RC_ACT", 4)
        assert await s.param.get_param_int("COM_OBL_RC_ACT") == 4
        assert await s.param.get_param_int("SYS_AUTOSTART") == 10040
        assert await s.param.get_param_float("MPC_XY_VEL_MAX") == pytest.approx(12.0)
        all_params = await s.param.get_all_params()
        names = {p.name for p in all_params.float_params} | {p.name for p in
                                                              all_params.int_params}
        assert {"NAV_ACC_RAD", "MPC_TILTMAX_AIR", "COM_OF_LOSS_T", "MIS_TAKEOFF_ALT",
                "MPC_Z_VEL_MAX_UP", "MPC_ACC_HOR"} <= names
        assert len(names) == s.stub.params.count


async def test_mavsdk_four_waypoint_mission_flown_to_the_end():
    def item(north, east, alt):
        lat = HOME[0] + math.degrees(north / 6371000.0)
        lon = HOME[1] + math.degrees(east / (6371000.0 * math.cos(math.radians(HOME[0]))))
        return MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=alt,
                           speed_m_s=3.0, is_fly_through=True, acceptance_radius_m=1.0)

    async with _Session(speed=10.0) as s:
        plan = MissionPlan([item(15, 0, 5), item(15, 15, 6), item(0, 15, 5), item(0, 0, 5)])
        await s.mission.set_return_to_launch_after_mission(False)
        await s.mission.upload_mission(plan)
        downloaded = await s.mission.download_mission()
        assert len(downloaded.mission_items) == 4
        assert downloaded.mission_items[1].latitude_deg == pytest.approx(
            plan.mission_items[1].latitude_deg, abs=1e-6)
        await s.action.arm()
        await s.mission.start_mission()
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.MISSION)
        seen = set()

        async def finished():
            progress = await s.mission.mission_progress()
            seen.add(progress.current)
            return await s.mission.is_mission_finished()
        await _eventually(finished, lambda done: done is True, 90)
        assert seen >= {1, 2, 3}
        p = _ned(s)
        assert math.hypot(p[0], p[1]) < 1.5 and -p[2] == pytest.approx(5.0, abs=1.0)
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.HOLD)


async def test_mavsdk_goto_and_return_to_launch():
    async with _Session(speed=10.0) as s:
        await s.take_off()
        await s.action.set_return_to_launch_altitude(8.0)
        lat = HOME[0] + math.degrees(10.0 / 6371000.0)
        await s.action.goto_location(lat, HOME[1], 488.0 + 4.0, 0.0)
        await _eventually(s.tel.position, lambda p: abs(p.latitude_deg - lat) < 5e-6, 30)
        p = _ned(s)
        assert p[0] == pytest.approx(10.0, abs=0.6) and -p[2] == pytest.approx(4.0, abs=0.4)
        await s.action.return_to_launch()
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.RETURN_TO_LAUNCH)
        await _eventually(s.tel.position, lambda p: p.relative_altitude_m > 7.5, 30)
        await _eventually(s.tel.in_air, lambda a: a is False, 60)
        p = _ned(s)
        assert math.hypot(p[0], p[1]) < 1.0


async def test_mavsdk_offboard_velocity_body_ned_and_position():
    async with _Session(speed=5.0) as s:
        await s.take_off()
        await s.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        await s.offboard.start()
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.OFFBOARD)
        yaw = _yaw(s.stub.ground_truth()["q"])
        await s.offboard.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(4.0 / s.stub.speed * 5)
        v = s.stub.ground_truth()["velocity_ned"]
        assert v[0] == pytest.approx(math.cos(yaw), abs=0.25)
        assert v[1] == pytest.approx(math.sin(yaw), abs=0.25)
        await s.offboard.set_velocity_ned(VelocityNedYaw(0.0, -1.0, 0.0, 0.0))
        await asyncio.sleep(4.0 / s.stub.speed * 5)
        v = s.stub.ground_truth()["velocity_ned"]
        assert v[1] == pytest.approx(-1.0, abs=0.25) and abs(v[0]) < 0.25
        await s.offboard.set_position_ned(PositionNedYaw(2.0, 2.0, -3.0, 0.0))
        await asyncio.sleep(10.0 / s.stub.speed * 5)
        p = _ned(s)
        assert (p[0], p[1], p[2]) == pytest.approx((2.0, 2.0, -3.0), abs=0.3)
        await s.offboard.stop()
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.HOLD)


async def test_mavsdk_offboard_started_100_times_without_a_refusal():
    """The MAVSDK pattern (one setpoint, then start) for each setpoint kind, 25 times each."""
    kinds = (
        lambda o: o.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0)),
        lambda o: o.set_position_ned(PositionNedYaw(0.0, 0.0, -2.0, 0.0)),
        lambda o: o.set_attitude(Attitude(0.0, 0.0, 0.0, 0.0)),
        lambda o: o.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0)),
    )
    async with _Session(speed=5.0) as s:
        refusals = 0
        for i in range(100):
            await kinds[i % 4](s.offboard)
            try:
                await s.offboard.start()
            except Exception:  # OffboardError: the vehicle refused the mode
                refusals += 1
            else:
                assert s.stub.mode == "OFFBOARD"
            await s.offboard.stop()
        assert refusals == 0


def _yaw(q) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


async def test_mavsdk_failure_injection_gps_off_needs_sys_failure_en():
    from mavsdk.asyncio.plugins.failure import FailureAsync
    from mavsdk.plugins.failure import FailureError, FailureType, FailureUnit
    from mavsdk.plugins.telemetry import FixType
    async with _Session(speed=2.0) as s:
        failure = FailureAsync(s.mavsdk_system)
        await _eventually(s.tel.gps_info, lambda g: g.fix_type == FixType.FIX_3D)
        with pytest.raises(FailureError, match="DISABLED"):    # MAVSDK read SYS_FAILURE_EN = 0
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        await s.param.set_param_int("SYS_FAILURE_EN", 1)
        failure = FailureAsync(s.mavsdk_system)
        await asyncio.sleep(0.5)
        await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        info = await _eventually(s.tel.gps_info, lambda g: g.fix_type == FixType.NO_FIX)
        assert info.num_satellites == 0
        await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
        await _eventually(s.tel.gps_info, lambda g: g.fix_type == FixType.FIX_3D)
        with pytest.raises(FailureError):                      # not modelled: unsupported
            await failure.inject(FailureUnit.SENSOR_BARO, FailureType.OFF, 0)


async def test_mavsdk_offboard_attitude_flown_then_land_and_auto_disarm():
    """``set_attitude`` (roll 8 deg at hover thrust) tilts the vehicle and carries it east;
    ``action.land`` then lands it and PX4's COM_DISARM_LAND disarms it."""
    async with _Session(speed=5.0) as s:
        await s.take_off()
        hover = s.stub.sim.hover
        await s.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, hover))
        await s.offboard.start()
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.OFFBOARD)
        east0 = _ned(s)[1]
        await s.offboard.set_attitude(Attitude(8.0, 0.0, 0.0, hover / math.cos(math.radians(8))))
        await asyncio.sleep(2.0 / s.stub.speed * 5)
        q = s.stub.ground_truth()["q"]
        w, x, y, z = q
        roll = math.degrees(math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)))
        assert roll == pytest.approx(8.0, abs=1.0)
        assert _ned(s)[1] - east0 > 1.0                   # positive roll: accelerates east
        await s.offboard.set_attitude(Attitude(0.0, 0.0, 0.0, hover))
        await s.offboard.stop()
        await s.action.land()
        await _eventually(s.tel.flight_mode, lambda m: m == FlightMode.LAND)
        await _eventually(s.tel.in_air, lambda a: a is False, 60)
        await _eventually(s.tel.armed, lambda a: a is False, 30)
