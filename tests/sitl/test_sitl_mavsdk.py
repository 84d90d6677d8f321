"""The stub driven by MAVSDK (native v4 binding), a real client this project did not write."""

from __future__ import annotations

import asyncio
import time

import pytest

from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, Vehicle
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import Attitude, OffboardAsync
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync

from sitl_stub.server import StubServer
from sitl_helpers import free_udp_port

pytestmark = pytest.mark.timeout(90)


async def _eventually(get, pred, timeout: float = 15.0):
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


async def test_mavsdk_discovers_px4_and_flies_arm_takeoff_offboard_land():
    port = free_udp_port()
    async with StubServer(bind_port=0, remote=("127.0.0.1", port), speed=3.0) as stub:
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=10.0)
            assert system is not None
            assert await system.autopilot_type() == Autopilot.PX4
            assert await system.vehicle_type() == Vehicle.MULTICOPTER
            assert await system.get_system_id() == 1
            tel, action, offboard = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)

            # Telemetry on the ground: landed, disarmed, Hold.
            await _eventually(tel.landed_state, lambda s: s == LandedState.ON_GROUND)
            assert await _eventually(tel.armed, lambda a: a is False) is False
            await _eventually(tel.flight_mode, lambda m: m == FlightMode.HOLD)
            await _eventually(tel.health_all_ok, lambda ok: ok is True)
            home = await _eventually(tel.home, lambda h: abs(h.latitude_deg - 47.397742) < 1e-6)
            assert home.absolute_altitude_m == pytest.approx(488.0, abs=0.01)

            # Parameters and stream rates through MAVSDK's own plugins.
            param = ParamAsync(system)
            assert await param.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(2.5)
            assert await param.get_param_int("SYS_HITL") == 0
            await action.set_takeoff_altitude(3.0)
            assert stub.sim.autopilot.takeoff_alt_param == pytest.approx(3.0)
            await tel.set_rate_position_velocity_ned(25.0)
            assert stub.streams.interval["local_position_ned"] == pytest.approx(0.04)

            await action.arm()
            await _eventually(tel.armed, lambda a: a is True)
            assert stub.armed

            await action.takeoff()
            await _eventually(tel.landed_state, lambda s: s == LandedState.IN_AIR)
            pos = await _eventually(tel.position, lambda p: p.relative_altitude_m > 2.8, 30)
            await _eventually(tel.flight_mode, lambda m: m == FlightMode.HOLD)
            truth = stub.ground_truth()
            assert pos.relative_altitude_m == pytest.approx(-truth["position_ned"][2], abs=0.3)
            assert pos.latitude_deg == pytest.approx(47.397742, abs=1e-4)

            # Offboard attitude: tilt 5 deg right at a little more than hover thrust.
            await offboard.set_attitude(Attitude(5.0, 0.0, 0.0, 0.50))
            await asyncio.sleep(0.3)  # MAVSDK streams the setpoint at 20 Hz
            await offboard.start()
            await _eventually(tel.flight_mode, lambda m: m == FlightMode.OFFBOARD)
            euler = await _eventually(tel.attitude_euler, lambda e: abs(e.roll_deg - 5.0) < 0.7)
            roll_truth = stub.ground_truth()["q"]
            assert abs(euler.pitch_deg) < 1.0 and roll_truth[1] > 0.03
            assert stub.counters["setpoints"] > 5
            await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.49))
            await offboard.stop()
            await _eventually(tel.flight_mode, lambda m: m == FlightMode.HOLD)

            await action.land()
            await _eventually(tel.flight_mode, lambda m: m == FlightMode.LAND)
            await _eventually(tel.landed_state, lambda s: s == LandedState.ON_GROUND, 40)
            await _eventually(tel.armed, lambda a: a is False, 20)  # COM_DISARM_LAND
            assert not stub.armed
            counters = stub.counters
            assert counters["malformed"] == 0 and counters["foreign_target"] == 0


async def test_mavsdk_offboard_loss_triggers_failsafe_hold_then_land():
    port = free_udp_port()
    async with StubServer(bind_port=0, remote=("127.0.0.1", port), speed=4.0) as stub:
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as mavsdk:
            handle = await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=10.0)
            action, offboard, tel = ActionAsync(system), OffboardAsync(system), TelemetryAsync(system)
            await _eventually(tel.landed_state, lambda s: s == LandedState.ON_GROUND)
            await action.arm()
            await action.takeoff()
            await _eventually(tel.position, lambda p: p.relative_altitude_m > 2.3, 30)
            await offboard.set_attitude(Attitude(0.0, 0.0, 0.0, 0.49))
            await asyncio.sleep(0.3)
            await offboard.start()
            assert await stub.wait_until(lambda s: s.mode == "OFFBOARD", 5)
            # The link drops: no more setpoints (nor anything else) from the client.
            await mavsdk.remove_connection(handle)
            assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER", 10, poll_s=0.001)
            # Hold COM_OF_LOSS_T = 1 s (sim time) after the last setpoint (50 Hz failsafe check).
            last_setpoint = stub.sim.autopilot.setpoint_times[1]
            assert 1.0 <= stub.time_s - last_setpoint <= 1.1
            assert stub.sim.autopilot.failsafe
            assert await stub.wait_until(lambda s: s.mode == "AUTO.LAND", 10)
            assert await stub.wait_until(lambda s: not s.armed, 30)
