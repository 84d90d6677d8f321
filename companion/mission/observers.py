"""The tick observers the mission declares (``ControlTick.observers``), each one job.

* ``TickLog``        every tick into the ``FlightLog`` (with the wall-clock send time);
* ``WaypointFeed``   tops the follower's path up from the survey's buffer (>= 3 segments
                     ahead); never waits: an empty buffer is counted, the target brakes;
* ``SurveyFeed``     every ``observe_period_s`` the pose flown (position, attitude from the
                     vehicle, ground speed; issue 15) to the survey (planner and estimator, in
                     the survey's worker thread) and to the coverage score.
"""

from __future__ import annotations

import math
from typing import Callable

from companion.logs.flightlog import STATE_CODES, FlightLog
from companion.mission.tick import TickRecord

__all__ = ["TickLog", "WaypointFeed", "SurveyFeed"]

_AHEAD_SEGMENTS = 3.0


class TickLog:
    """Writes each tick to the flight log; ``planner_state()`` names the current waypoint."""

    def __init__(self, log: FlightLog, planner_state: Callable[[], str]) -> None:
        self.log = log
        self.planner_state = planner_state

    def on_tick(self, r: TickRecord) -> None:
        pose, cmd = r.pose, r.command
        if cmd is None:
            self.log.tick(t=pose.time_s, position=pose.position_ned, velocity=pose.velocity_ned,
                          q=pose.q_wxyz, airborne=1.0 if r.airborne else 0.0)
            return
        self.log.tick(
            t=pose.time_s, position=pose.position_ned, velocity=pose.velocity_ned, q=pose.q_wxyz,
            target_position=cmd.target_position, target_velocity=cmd.target_velocity,
            position_error=cmd.position_error, gamma=cmd.gamma, gamma_max=cmd.gamma_max,
            planner_state=STATE_CODES.get(self.planner_state(), 0), u_des=cmd.u_des,
            rpy=(cmd.roll, cmd.pitch, cmd.yaw), thrust=r.thrust_sent,
            hover_thrust=cmd.hover_thrust, tick_us=r.tick_us, latency_us=r.latency_us,
            sent_wall_s=r.sent_wall_s, surveying=1.0 if r.surveying else 0.0, streaming=1.0,
            airborne=1.0)


class WaypointFeed:
    """While surveying, hands the next buffered waypoint to the path when < 3 segments remain.

    ``take()`` returns a waypoint or None (buffer empty); ``exhausted()`` is True when the
    source has no more; ``append(xy, state)`` puts one on the path; ``late()`` is called once
    per episode of an empty buffer while the source is not exhausted.
    """

    def __init__(self, follower, take, exhausted, append, late) -> None:
        self.follower = follower
        self.take, self.exhausted, self.append, self.late = take, exhausted, append, late
        self.state = "NONE"
        self._starved = False

    def on_tick(self, r: TickRecord) -> None:
        if not r.surveying or self.follower.remaining_segments >= _AHEAD_SEGMENTS:
            return
        wp = self.take()
        if wp is None:
            if not self._starved and not self.exhausted():
                self._starved = True
                self.late()
            return
        self._starved = False
        self.state = wp.state
        self.append(wp.xy, wp.state)


class SurveyFeed:
    """Every ``period_s`` of vehicle time while surveying: ``observe(position_ned, q_wxyz,
    ground_speed, t)``."""

    def __init__(self, observe: Callable[[tuple, tuple, float, float], None], period_s: float) -> None:
        self.observe = observe
        self.period_s = float(period_s)
        self._last_t = -math.inf

    def on_tick(self, r: TickRecord) -> None:
        if not r.surveying:
            return
        t = r.pose.time_s
        if t - self._last_t >= self.period_s:
            self._last_t = t
            p, v = r.pose.position_ned, r.pose.velocity_ned
            self.observe(tuple(float(c) for c in p), tuple(float(c) for c in r.pose.q_wxyz),
                         math.hypot(float(v[0]), float(v[1])), t)
