"""A fleet member's mission waits for its take-off column on the ground, unarmed (issue 18,
sixth pass), against the fake PX4 of tests/mavlink_io: nothing is armed while the fleet's
airspace says the column is taken; a stop while it waits lands nothing and leaves it landed
for the others; the poses reach the airspace from the connect phase on. The transit flies the
airspace's legs (a hold appends nothing) and ends at rest on the survey's start."""

from __future__ import annotations

import asyncio
import dataclasses

import numpy as np
import pytest

from companion.config import CompanionConfig, LinkConfig
from companion.logs.flightlog import FlightLog
from companion.mavlink_io.vehicle import Vehicle
from companion.mission import Mission, Survey
from mavlink_io.fake_px4 import FakePX4

pytestmark = pytest.mark.timeout(60)

BUSY = "member 1 airborne in the column (0.40 m away, clearance 2.5 m)"


class _Airspace:
    """A scripted ``mission.airspace.Airspace``: the column is taken for the first ``blocked``
    asks, then ``on_go()`` and free."""

    def __init__(self, blocked: int, on_go) -> None:
        self.blocked, self.on_go = blocked, on_go
        self.asked = self.located = 0
        self.stop_at = None
        self.stages: list[str] = []

    def locate(self, position_ned) -> None:
        self.located += 1

    def set_stage(self, stage, plan=None) -> None:
        self.stages.append(stage)

    def takeoff(self, position_ned):
        self.asked += 1
        if self.stop_at is not None and self.asked == self.stop_at[0]:
            self.stop_at[1]()
        if self.asked <= self.blocked:
            return BUSY
        self.on_go()
        return None

    def leg(self, prev_xy, goal_xy, bounds=None):
        return goal_xy

    def landing_step(self, position_ned, bounds=None):
        return None


async def _fly(tmp_path, blocked: int, stop_while_waiting: bool):
    link = LinkConfig(command_timeout_s=0.2, command_retries=2, connect_timeout_s=3.0, heartbeat_rate_hz=5.0,
                      pose_rate_hz=50.0, command_in_progress_timeout_s=2.0)
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", link)
    fake = await FakePX4.start(vehicle.transport.local_address[1])
    base = CompanionConfig()
    config = dataclasses.replace(base, link=link, mission=dataclasses.replace(base.mission, disarm_timeout_s=0.2,
                                                                         read_vehicle_limits=False))
    log = FlightLog(tmp_path)
    at_go = []
    mission = None

    def go():
        at_go.append(len(fake.received))
        mission.request_stop("test: stop after the take-off decision")

    air = _Airspace(blocked, go)
    survey = Survey(log, config.planner, waypoints=[[0.0, 0.0], [1.0, 0.0]], airspace=air)
    mission = Mission(vehicle, config, survey, log, say=lambda _m: None)
    if stop_while_waiting:  # taken for good; a stop (Ctrl-C) after 30 asks
        air.blocked = 10**9
        air.stop_at = (30, lambda: mission.request_stop("test: stop while waiting"))
    try:
        await mission.run()
    finally:
        await vehicle.close()
        fake.close()
    arms = [i for i, m in enumerate(fake.received) if m.get_type() == "COMMAND_LONG" and m.command == 400
            and m.param1 == 1.0]
    return air, arms, at_go, log


async def test_the_take_off_waits_unarmed_until_the_column_is_clear(tmp_path):
    air, arms, at_go, log = await _fly(tmp_path, blocked=25, stop_while_waiting=False)
    assert air.asked == 26 and at_go  # asked on every pose until it went
    assert arms and arms[0] >= at_go[0]  # armed only after the column was clear
    assert air.located >= 25  # the poses reached the fleet from the connect phase on
    events = [e["message"] for e in log.events]
    assert f"take-off waits on the ground: {BUSY}" in events and "take-off column clear" in events
    assert events.index("take-off column clear") < next(i for i, m in enumerate(events) if m.startswith("arming"))
    assert air.stages[-1] == "landed"


async def test_a_stop_while_waiting_for_the_column_arms_nothing_and_leaves_it_landed(tmp_path):
    air, arms, at_go, log = await _fly(tmp_path, blocked=0, stop_while_waiting=True)
    assert air.asked == 30 and not at_go  # the stop ended the wait at once
    assert arms == []  # never armed
    assert air.stages[-1] == "landed"  # the others no longer wait for it
    assert not any(e["message"].startswith("arming") for e in log.events)


class _Pose:
    def __init__(self, t, xy):
        self.time_s, self.position_ned, self.velocity_ned = t, np.array([xy[0], xy[1], -1.0]), np.zeros(3)


class _Legs:
    """A vehicle that is where its last waypoint is once the follower has it (no physics), a
    follower whose path is always flown out, and a scripted airspace: it holds twice, then
    gives legs of 1 m along east."""

    def __init__(self):
        self.t, self.xy = 0.0, (0.0, 0.0)
        self.pose = _Pose(0.0, self.xy)
        self.appended, self.stages, self.asked = [], [], 0
        self.remaining_segments, self.waiting_at_end = 0.0, True

    async def next_pose(self, timeout):
        self.t += 0.02
        self.pose = _Pose(self.t, self.xy)

    def leg(self, prev_xy, goal_xy, bounds=None):
        self.asked += 1
        if self.asked <= 2:
            return np.asarray(prev_xy, dtype=float)  # a hold
        return np.minimum(np.asarray(prev_xy, dtype=float) + (0.0, 1.0), goal_xy)

    def set_stage(self, stage, plan=None):
        self.stages.append((stage, None if plan is None else np.asarray(plan, dtype=float)))

    def append(self, xy, state, altitude_m=None):
        self.appended.append((tuple(xy), state))
        self.xy = xy


async def test_the_transit_flies_the_airspaces_legs_holds_without_a_waypoint_and_ends_at_rest_on_the_start():
    from types import SimpleNamespace

    from companion.mission.airspace import QUERY_S, RESERVE_M, fly_legs

    legs = _Legs()
    cfg = SimpleNamespace(mission=SimpleNamespace(start_tolerance_m=0.3), link=SimpleNamespace(pose_timeout_s=0.25))
    m = SimpleNamespace(vehicle=legs, tick=SimpleNamespace(follower=legs), config=cfg, append=legs.append,
                        survey=SimpleNamespace(umap=None), last_appended=None, stopping=lambda: False,
                        failsafe_event=asyncio.Event())
    assert await fly_legs(m, legs, (0.0, 3.0), timeout_s=30.0)
    assert legs.appended == [((0.0, 1.0), "TRANSIT"), ((0.0, 2.0), "TRANSIT")] + [((0.0, 3.0), "TRANSIT")] * 3
    assert legs.asked == 5  # two holds (asked again QUERY_S later, nothing appended), then 3 legs
    assert legs.t >= 2 * QUERY_S
    stage, plan = legs.stages[0]  # the committed path: the legs given out and RESERVE_M beyond
    assert stage == "airborne"
    np.testing.assert_allclose(plan, [(0.0, 0.0), (0.0, 1.0), (0.0, 1.0 + RESERVE_M)])
