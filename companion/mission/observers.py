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

from companion.logs.columns import ROW_WIDTH, STATE_CODES
from companion.logs.flightlog import FlightLog
from companion.mission.tick import TickRecord

__all__ = ["TickLog", "WaypointFeed", "SurveyFeed"]

_AHEAD_SEGMENTS = 3.0


class TickLog:
    """Writes each tick to the flight log; ``planner_state()`` names the current waypoint."""

    def __init__(self, log: FlightLog, planner_state: Callable[[], str]) -> None:
        self.log = log
        self.planner_state = planner_state

    def on_tick(self, r: TickRecord) -> None:
        """One row in ``TICK_COLUMNS`` order, written in one step (``tick_row``)."""
        pose, cmd = r.pose, r.command
        p, v, q = pose.position_ned, pose.velocity_ned, pose.q_wxyz
        if cmd is None:
            self.log.tick_row((pose.time_s, p[0], p[1], p[2], v[0], v[1], v[2], q[0], q[1], q[2], q[3])
                              + _IDLE_TAIL[r.airborne])
            return
        tp, tv, u = cmd.target_position, cmd.target_velocity, cmd.u_des
        self.log.tick_row((
            pose.time_s, p[0], p[1], p[2], v[0], v[1], v[2], q[0], q[1], q[2], q[3],
            tp[0], tp[1], tp[2], tv[0], tv[1], tv[2], cmd.position_error, cmd.gamma, cmd.gamma_max,
            STATE_CODES.get(self.planner_state(), 0), u[0], u[1], u[2], cmd.roll, cmd.pitch, cmd.yaw,
            r.thrust_sent, cmd.hover_thrust, r.tick_us, r.latency_us, 1.0 if r.surveying else 0.0, 1.0,
            1.0, r.sent_wall_s))


# The columns after ``q`` of a tick that sent nothing: zeros, then airborne and sent_wall_s.
_IDLE_TAIL = {flag: (0.0,) * (ROW_WIDTH - 13) + (1.0 if flag else 0.0, 0.0) for flag in (False, True)}


class WaypointFeed:
    """While surveying, hands the next buffered waypoint to the path when < 3 segments remain.

    ``take()`` returns a waypoint or None (buffer empty); ``exhausted()`` is True when the
    source has no more; ``append(xy, state, altitude_m)`` puts one on the path (altitude
    None: the mission's); ``late()`` is called once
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
        self.append(wp.xy, wp.state, wp.altitude_m)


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
