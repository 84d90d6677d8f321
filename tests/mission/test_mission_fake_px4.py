"""The whole mission against the fake PX4 of tests/mavlink_io (no physics, loopback UDP).

Ownership (an armed airborne vehicle refused with nothing sent), Ctrl-C before any autopilot,
the planner checked on the ground, and the hand-over from the autopilot's own command.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math

import pytest
from pymavlink.dialects.v20 import common as mav

from companion.config import CompanionConfig
from companion.logs.flightlog import FlightLog
from companion.mavlink_io.vehicle import Vehicle
from companion.mission import Mission, Survey, VehicleNotOurs
from mavlink_io.fake_px4 import FakePX4

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def fast_link():
    from companion.config import LinkConfig

    return LinkConfig(command_timeout_s=0.2, command_retries=2, connect_timeout_s=3.0,
                      heartbeat_rate_hz=5.0, pose_rate_hz=50.0, command_in_progress_timeout_s=2.0)


def _mission(vehicle, tmp_path, **kw):

    config = dataclasses.replace(CompanionConfig(), link=vehicle.config)
    log = FlightLog(tmp_path)
    survey = Survey(log, config.planner, waypoints=[[0.0, 0.0], [1.0, 0.0]])
    return Mission(vehicle, config, survey, log, say=lambda _m: None, **kw)


async def test_an_armed_airborne_vehicle_is_refused_with_nothing_sent(fast_link, tmp_path):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    fake = await FakePX4.start(vehicle.transport.local_address[1])
    fake.armed, fake.landed_state = True, 2  # IN_AIR, under someone else's control
    try:
        with pytest.raises(VehicleNotOurs, match="--take-over"):
            await _mission(vehicle, tmp_path).run()
        sent = {m.get_type() for m in fake.received} - {"HEARTBEAT"}
        assert sent == {"COMMAND_LONG"}
        assert {m.command for m in fake.received if m.get_type() == "COMMAND_LONG"} == {511}
    finally:
        await vehicle.close()
        fake.close()


async def test_stop_with_no_autopilot_returns_within_a_second(fast_link, tmp_path):
    import time

    vehicle = await Vehicle.open("udpin://127.0.0.1:0",
                                 dataclasses.replace(fast_link, connect_timeout_s=10.0))
    mission = _mission(vehicle, tmp_path)
    try:
        asyncio.get_running_loop().call_later(0.2, mission.request_stop, "interrupted")
        t0 = time.monotonic()
        outcome = await mission.run()
        assert time.monotonic() - t0 < 1.0
        assert outcome.reason == "interrupted" and not outcome.landed
    finally:
        await vehicle.close()


async def test_a_planner_that_cannot_be_built_stops_the_mission_before_arming(fast_link, tmp_path):

    def broken(start_xy):
        raise ValueError(f"planner: method not registered (start {start_xy.tolist()})")

    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    fake = await FakePX4.start(vehicle.transport.local_address[1])
    try:
        base = CompanionConfig()  # the fake answers no PARAM_REQUEST_READ: limits not asked (6 x 2 s)
        config = dataclasses.replace(base, link=fast_link, mission=dataclasses.replace(
            base.mission, read_vehicle_limits=False))
        log = FlightLog(tmp_path)
        mission = Mission(vehicle, config, Survey(log, config.planner, make_source=broken), log,
                          say=lambda _m: None)
        outcome = await mission.run()
        assert "method not registered" in (outcome.error or "")
        commands = {m.command for m in fake.received if m.get_type() == "COMMAND_LONG"}
        assert 400 not in commands and 22 not in commands  # never armed, never took off
        assert not fake.armed and not outcome.ok
    finally:
        await vehicle.close()
        fake.close()


class _HoveringPX4(FakePX4):
    """A vehicle hovering still at 1 m whose own controller commands ``thrust`` at a 0.1 rad
    roll (ATTITUDE_TARGET) while it is not in OFFBOARD."""

    thrust = 0.25
    q_roll = [math.cos(0.05), math.sin(0.05), 0.0, 0.0]

    def datagram_received(self, data: bytes, addr) -> None:  # + MPC_THR_HOVER (not used)
        before = len(self.received)
        super().datagram_received(data, addr)
        for m in self.received[before:]:
            if m.get_type() == "PARAM_REQUEST_READ" and m.param_id == "MPC_THR_HOVER":
                self.send(mav.MAVLink_param_value_message(b"MPC_THR_HOVER", 0.3, 9, 1, 0))

    async def _streams(self) -> None:
        while True:
            await asyncio.sleep(0.02)
            t = self.time_ms()
            self.send(mav.MAVLink_attitude_quaternion_message(t, 1.0, 0.0, 0.0, 0.0, 0, 0, 0))
            x, y, z = self.position
            self.send(mav.MAVLink_local_position_ned_message(t, x, y, z, 0.0, 0.0, 0.0))
            if self.custom_mode != 6 << 16:
                self.send(mav.MAVLink_attitude_target_message(t, 7, self.q_roll, 0, 0, 0, self.thrust))


@pytest.mark.timeout(60)
async def test_the_mission_hands_over_from_the_autopilots_own_command(fast_link, tmp_path):

    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link)
    fake = await _HoveringPX4.start(vehicle.transport.local_address[1])
    fake.position = [0.0, 0.0, -1.0]
    try:
        base = CompanionConfig()
        config = dataclasses.replace(base, link=fast_link, mission=dataclasses.replace(
            base.mission, duration_s=1.0, disarm_timeout_s=0.2, start_tolerance_m=5.0,
            read_vehicle_limits=False))  # the fake answers no PARAM_REQUEST_READ (6 x 2 s)
        log = FlightLog(tmp_path)
        mission = Mission(vehicle, config, Survey(log, config.planner, waypoints=[[0.0, 0.0], [0.5, 0.0]]),
                          log, say=lambda _m: None)
        outcome = await mission.run()
        assert outcome.hover_source == "attitude_target"
        assert outcome.hover_thrust == pytest.approx(0.25, abs=1e-6)
        switch = next(i for i, m in enumerate(fake.received) if m.get_type() == "COMMAND_LONG"
                      and m.command == 176 and m.param2 == 6.0)
        setpoints = [(i, m) for i, m in enumerate(fake.received) if m.get_type() == "SET_ATTITUDE_TARGET"]
        before = [m for i, m in setpoints if i < switch]
        after = [m for i, m in setpoints if i > switch]
        assert before, "setpoints stream before the switch"
        for m in before:  # until the switch: exactly the autopilot's own command
            assert m.thrust == pytest.approx(0.25, abs=1e-6)
            assert list(m.q) == pytest.approx(fake.q_roll, abs=1e-6)
        rolls = [2.0 * math.atan2(m.q[1], m.q[0]) for m in after[:60]]
        assert rolls[0] == pytest.approx(0.1, abs=0.01)  # the blend starts where PX4 was
        # ... and leaves it gradually. The blend is inside the follower, whose inner-loop model
        # sees the blended roll and corrects the drift it predicts (the fake vehicle does not
        # fly it): a level undershoot of ~2 mrad, dropped by the reset at the survey start.
        assert all(b <= a + 2e-3 for a, b in zip(rolls, rolls[1:]))
        assert min(rolls) > -0.005
        assert abs(rolls[-1]) < 0.05
        assert outcome.landed and outcome.disarmed
    finally:
        await vehicle.close()
        fake.close()
