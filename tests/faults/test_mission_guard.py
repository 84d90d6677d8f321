"""At the mission level nothing bad reaches the wire, whatever poses the vehicle reports.

The mission's control tick is fed absurd (finite) poses — positions a thousand kilometres
away, velocities of 1 km/s, vehicle time that jumps ahead or goes back (an autopilot reboot) —
through a stand-in vehicle whose ``send_attitude_target`` is the real setpoint guard. Every
pose gets exactly one setpoint, every setpoint sent passed the guard (finite unit quaternion,
tilt and thrust within the follower's limits; a refused one falls back to level hover), and the
control loop never stops.
"""

from __future__ import annotations

import asyncio
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.config import CompanionConfig
from companion.logs.flightlog import FlightLog
from companion.mavlink_io.pose import Pose
from companion.mavlink_io.setpoint import SetpointLimits, check_attitude_setpoint
from companion.follower import Follower
from companion.mission import ControlTick
from companion.mission.observers import TickLog

CONFIG = CompanionConfig()
F = CONFIG.follower
LIMITS = SetpointLimits(F.thrust_min, F.thrust_max, math.radians(F.max_tilt_deg) + 1e-4)


class GuardedVehicle:
    """Just what the control loop uses; the guard is the real one."""

    def __init__(self, poses):
        self._poses = poses
        self.pose = None
        self.armed, self.landed_state = True, "IN_AIR"
        self.events: list[str] = []
        self.sent: list[tuple[tuple, float]] = []
        self.refused = 0

    async def poses(self):
        for p in self._poses:
            self.pose = p
            yield p
            await asyncio.sleep(0)

    def send_attitude_target(self, q, thrust, time_s=None):
        try:
            q, thrust = check_attitude_setpoint(q, thrust, LIMITS)
        except ValueError:
            self.refused += 1
            raise
        self.sent.append((q, thrust))
        return True


finite = st.floats(allow_nan=False, allow_infinity=False, width=32)
pose_step = st.tuples(
    st.tuples(*(st.floats(-1e6, 1e6, allow_nan=False),) * 3),        # position NED, m
    st.tuples(*(st.floats(-1e3, 1e3, allow_nan=False),) * 3),        # velocity NED, m/s
    st.one_of(st.floats(0.0, 0.05), st.floats(0.05, 30.0), st.floats(-50.0, 0.0)),  # dt, s
)


def _tick(vehicle, log) -> ControlTick:
    """The mission's control tick, streaming, holding (0, 0, -1), with the log observer."""
    tick = ControlTick(vehicle, converged_m=0.3,
                       on_breach=lambda b: None,
                       say_event=lambda kind, msg: vehicle.events.append(msg))
    tick.follower = Follower(CONFIG.follower, mass_kg=1.0, hover_thrust=0.49)
    tick.follower.append_waypoint((0.0, 0.0, -1.0))
    tick.observers.append(TickLog(log, lambda: "NONE"))
    tick.start_streaming()
    return tick


def _poses(steps):
    t = 100.0
    out = []
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for pos, vel, dt in steps:
        t = max(0.0, t + dt)
        out.append(Pose(t, np.array(pos), np.array(vel), q, t, 0.0))
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(pose_step, min_size=1, max_size=60))
def test_absurd_poses_never_put_a_bad_setpoint_on_the_wire(tmp_path_factory, steps):
    poses = _poses(steps)
    vehicle = GuardedVehicle(poses)
    log = FlightLog(tmp_path_factory.mktemp("log"))
    tick = _tick(vehicle, log)
    asyncio.run(tick.run())
    assert tick.error is None, tick.error
    assert len(vehicle.sent) == len(poses)  # one setpoint per pose, level hover when refused
    for q, thrust in vehicle.sent:
        assert all(math.isfinite(c) for c in q) and abs(math.sqrt(sum(c * c for c in q)) - 1) < 1e-6
        assert LIMITS.thrust_min <= thrust <= LIMITS.thrust_max
        assert 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2) >= math.cos(LIMITS.max_tilt_rad) - 1e-9


def test_vehicle_clock_going_back_does_not_stop_the_control_loop(tmp_path):
    """An autopilot reboot (the pose assembler accepts a new time base) mid-flight."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    times = [50.0 + 0.02 * k for k in range(20)] + [0.5 + 0.02 * k for k in range(20)]
    poses = [Pose(t, np.zeros(3) + [0, 0, -1.0], np.zeros(3), q, t, 0.0) for t in times]
    vehicle = GuardedVehicle(poses)
    log = FlightLog(tmp_path)
    tick = _tick(vehicle, log)
    asyncio.run(tick.run())
    assert tick.error is None
    assert len(vehicle.sent) == len(poses) and vehicle.refused == 0
    assert any("time went back" in m for m in vehicle.events)
    assert len(log) == len(poses)
