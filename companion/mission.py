"""The mission: the one place that wires map source, planner, follower and vehicle.

Phases (each logged as an event and printed):

1. ``connect``  — wait for the autopilot's HEARTBEAT, request the pose and status streams;
2. ``pose``     — wait for a healthy pose stream;
3. ``takeoff``  — arm and AUTO.TAKEOFF to the survey altitude (``mission.start_mode:
   takeoff``), or take over a vehicle already in the air (``airborne``);
4. ``offboard`` — the control loop starts streaming setpoints (the follower holding the
   current position), then OFFBOARD is requested: PX4 refuses it unless setpoints stream;
5. ``survey``   — one ``SET_ATTITUDE_TARGET`` per pose: the virtual target moves along the
   B-spline through the waypoints, which the planner hands over on demand as the target
   nears the end of the path; ``dt`` comes from the vehicle's timestamps; map updates from
   the map source reach the planner while flying;
6. ``land``     — AUTO.LAND, wait until landed and disarmed (PX4 disarms by itself after
   touchdown; the companion disarms if it does not).

The survey ends when the flight time reaches ``mission.duration_s``, when the waypoint source
is exhausted and the target waits at the end of the path, when the surveillance score reaches
``mission.target_score``, or on ``request_stop()`` (Ctrl-C). Link health, checked in wall
time: a pose older than ``link.pose_timeout_s`` or a heartbeat older than
``link.heartbeat_timeout_s`` makes the companion stop streaming and ask for AUTO.LOITER
(hold); the failsafe is logged and reported, and when the link comes back the vehicle is
landed (not before: a land request would race the hold). The autopilot leaving OFFBOARD by
itself (its offboard-loss failsafe, a pilot) is a failsafe too: streaming stops, no hold is
requested (it would cancel an autopilot landing) and the vehicle is landed. Nothing here raises out of ``run()`` for a link or autopilot problem: the outcome is
in the returned summary.
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np

from companion.config import CompanionConfig
from companion.logs.flightlog import STATE_CODES, FlightLog
from companion.follower import Follower
from companion.mavlink_io.errors import CommandError, LinkError
from companion.mavlink_io.setpoint import SetpointError
from companion.evaluation.metrics import CoverageRaster

__all__ = ["Mission", "WaypointSource", "FixedWaypoints", "MissionOutcome"]


class WaypointSource(Protocol):
    """Where to look next: the planner's ``WaypointGenerator`` or a fixed list."""

    def next_waypoint(self): ...  # -> object with .xy (north, east) and .state

    @property
    def done(self) -> bool: ...


@dataclass(frozen=True)
class _Waypoint:
    xy: np.ndarray
    state: str = "FIXED"


class FixedWaypoints:
    """A predefined list of (north, east) waypoints (the thesis's flight Tests 1 and 2)."""

    def __init__(self, points):
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) == 0:
            raise ValueError(f"waypoints must be a non-empty list of [north, east], got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("waypoints contain NaN or infinity")
        self._pts = pts
        self._next = 0

    @property
    def done(self) -> bool:
        return self._next >= len(self._pts)

    def next_waypoint(self) -> _Waypoint:
        if self.done:
            raise StopIteration("no more waypoints")
        wp = _Waypoint(self._pts[self._next].copy())
        self._next += 1
        return wp


@dataclass
class MissionOutcome:
    """What happened: the end reason, whether the vehicle ended landed and disarmed, failsafes."""

    reason: str = "not started"
    landed: bool = False
    disarmed: bool = False
    failsafes: list[dict] | None = None
    error: str | None = None
    survey_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None and not self.failsafes and self.landed and self.disarmed


class Mission:
    """One surveillance flight over ``vehicle`` (a connected-or-not ``Vehicle``).

    ``make_waypoints(start_xy)`` builds the waypoint source when the survey starts, at
    ``start_xy`` or, without one, where the vehicle is then.
    """

    def __init__(
        self,
        vehicle,
        config: CompanionConfig,
        make_waypoints: Callable[[np.ndarray], WaypointSource],
        log: FlightLog,
        *,
        start_xy=None,
        map_source=None,
        say: Callable[[str], None] = print,
        umap=None,
    ):
        self.vehicle = vehicle
        self.config = config
        self.make_waypoints = make_waypoints
        self.waypoints: WaypointSource | None = None  # made when the survey starts
        self.log = log
        self.start_xy = None if start_xy is None else np.asarray(start_xy, dtype=float)
        self.map_source = map_source
        self.say = say
        # The flown trajectory's coverage of the current map (SPEC §1), for mission.target_score.
        self._coverage = None
        self._last_xy: tuple[float, float] | None = None
        if umap is not None and config.mission.target_score > 0:
            self._coverage = CoverageRaster(umap, config.planner.sensor_radius_m)
        vc = config.vehicle
        self.follower = Follower(config.follower, mass_kg=vc.mass_kg, hover_thrust=vc.hover_thrust)
        self.outcome = MissionOutcome(failsafes=[])
        self._stop_reason: str | None = None
        self._stop_event = asyncio.Event()
        self._streaming = False
        self._surveying = False
        self._survey_t0: float | None = None
        self._prev_t: float | None = None
        self._state = "NONE"
        self._last_observe_t = -math.inf
        self._failsafe = asyncio.Event()
        # OFFBOARD accepted and seen in the HEARTBEAT, until landing: the autopilot leaving it
        # (its own failsafe, a pilot) ends the mission
        self._expect_offboard = False
        self._seen_offboard = False
        self._control_error: BaseException | None = None
        self._altitude = config.mission.altitude_m
        self._last_appended: tuple[float, float, float] | None = None

    # ------------------------------------------------------------------ public
    def request_stop(self, reason: str = "stop requested") -> None:
        """End the survey and land (Ctrl-C, SIGTERM); safe to call from a signal handler."""
        if self._stop_reason is None:
            self._stop_reason = reason
        self._stop_event.set()

    async def run(self) -> MissionOutcome:
        """Fly the whole mission; returns the outcome (never raises for link problems)."""
        control = asyncio.create_task(self._control_loop(), name="control")
        watchdog = None
        try:
            await self._phase_connect()
            watchdog = asyncio.create_task(self._watchdog(), name="watchdog")
            await self._phase_takeoff()
            if not self._stopping():
                await self._phase_offboard()
            if not self._stopping():
                await self._phase_survey()
        except (LinkError, CommandError, asyncio.TimeoutError) as exc:
            self.outcome.error = str(exc) or type(exc).__name__
            self._event("error", self.outcome.error)
        finally:
            if self._control_error is not None and self.outcome.error is None:
                self.outcome.error = f"control loop: {self._control_error}"
            self._surveying = False
            self.outcome.reason = self._stop_reason or self.outcome.reason
            if watchdog is not None and self._failsafe.is_set():
                # hold first, land once the link is back (the watchdog waits for it, bounded
                # by recovery_timeout_s); landing at once would race the hold request and its
                # retries, and the vehicle would switch between Hold and Land
                try:
                    await watchdog
                except (asyncio.CancelledError, Exception):  # noqa: BLE001
                    pass
            await self._phase_land()
            self._streaming = False
            for task in (control, watchdog):
                if task is not None:
                    task.cancel()
                    try:
                        await task
                    except (asyncio.CancelledError, Exception):  # noqa: BLE001
                        pass
        return self.outcome

    # ------------------------------------------------------------------ helpers
    def _vt(self) -> float | None:
        pose = self.vehicle.pose
        return None if pose is None else pose.time_s

    def _event(self, kind: str, message: str, **extra) -> None:
        self.log.event(kind, message, self._vt(), **extra)
        self.say(f"[{kind}] {message}")

    def _stopping(self) -> bool:
        return self._stop_event.is_set()

    # ------------------------------------------------------------------ phases
    async def _phase_connect(self) -> None:
        v = self.vehicle
        self._event("phase", "connect: waiting for the autopilot")
        await v.connect(self.config.link.connect_timeout_s)
        self._event("phase", f"autopilot found (system {v.autopilot[0]}, component {v.autopilot[1]})")
        # A healthy pose stream: several poses in a row within the pose timeout each.
        for _ in range(10):
            await v.next_pose(max(1.0, 5 * self.config.link.pose_timeout_s))
        p = v.pose.position_ned
        self._event("phase", f"pose stream healthy at N {p[0]:.2f} E {p[1]:.2f} D {p[2]:.2f}")

    async def _phase_takeoff(self) -> None:
        v = self.vehicle
        mission = self.config.mission
        if mission.start_mode == "airborne":
            if not (v.armed and v.landed_state == "IN_AIR"):
                raise LinkError(
                    f"start_mode airborne, but the vehicle is {'armed' if v.armed else 'disarmed'} "
                    f"and {v.landed_state.lower()}"
                )
            self._event("phase", "taking over a vehicle in the air")
            return
        self._event("phase", f"arming and taking off to {self._altitude:.2f} m")
        await v.arm()
        await v.takeoff(self._altitude)
        target_down = -self._altitude

        def climbed(veh) -> bool:
            p = veh.pose
            return p is not None and abs(p.position_ned[2] - target_down) <= 0.05 and abs(p.velocity_ned[2]) < 0.1

        deadline = time.monotonic() + self.config.mission.takeoff_timeout_s
        while not climbed(v):
            if self._stopping():
                return
            if time.monotonic() > deadline:
                raise LinkError(f"takeoff did not reach {self._altitude:.2f} m within {self.config.mission.takeoff_timeout_s:g} s")
            await v.next_pose(max(1.0, 5 * self.config.link.pose_timeout_s))
        self._event("phase", f"airborne at {-v.pose.position_ned[2]:.2f} m ({v.flight_mode})")

    async def _phase_offboard(self) -> None:
        v = self.vehicle
        p = v.pose.position_ned
        hold = (float(p[0]), float(p[1]), -self._altitude)
        self.follower.reset(clear_path=True)
        self.follower.append_waypoint(hold)
        self._prev_t = None
        self._streaming = True
        # PX4 wants the stream before the switch (> 2 Hz); give it a good half second.
        t0 = v.pose.time_s
        while v.pose.time_s - t0 < 0.5:
            await v.next_pose(max(1.0, 5 * self.config.link.pose_timeout_s))
        self._event("phase", "setpoints streaming; switching to OFFBOARD")
        await v.set_mode("OFFBOARD")
        self._expect_offboard = True
        self._event("phase", "OFFBOARD")

    async def _phase_survey(self) -> None:
        v = self.vehicle
        mission = self.config.mission
        if self.start_xy is not None and np.hypot(*(v.pose.position_ned[:2] - self.start_xy)) > mission.start_tolerance_m:
            await self._transit(self.start_xy)
            if self._stopping() or self._failsafe.is_set():
                return
        start = np.asarray(v.pose.position_ned[:2], dtype=float) if self.start_xy is None else self.start_xy
        self.waypoints = self.make_waypoints(start)
        # The survey path starts on the start point itself (the vehicle hovers within
        # start_tolerance_m of it): its measured position a few cm off would put a kink, even a
        # step backwards, between the first two control points.
        self.follower.reset(clear_path=True)
        self._last_appended = None
        self._append((float(start[0]), float(start[1])), "START")
        self._survey_t0 = v.pose.time_s
        self._surveying = True
        self._event("phase", f"survey for up to {mission.duration_s:g} s")
        map_task = asyncio.create_task(self._map_updates(), name="maps") if self.map_source is not None else None
        try:
            while not self._stopping():
                if self._failsafe.is_set():
                    break
                if self._control_error is not None:
                    break
                elapsed = v.pose.time_s - self._survey_t0
                if elapsed >= mission.duration_s:
                    self._stop_reason = self._stop_reason or "duration reached"
                    break
                if self.waypoints.done and self.follower.waiting_at_end:
                    self._stop_reason = self._stop_reason or "waypoints done"
                    break
                if self._coverage is not None and self._coverage.covered_fraction() >= mission.target_score:
                    self._stop_reason = self._stop_reason or f"target score {mission.target_score:g} reached"
                    break
                try:
                    await asyncio.wait_for(self._stop_event.wait(), 0.05)
                except asyncio.TimeoutError:
                    pass
        finally:
            if map_task is not None:
                map_task.cancel()
            self._surveying = False
            self.outcome.survey_time_s = float(v.pose.time_s - self._survey_t0)
        self._event("phase", f"survey ended: {self._stop_reason or 'failsafe'} after {self.outcome.survey_time_s:.1f} s")

    async def _transit(self, xy) -> None:
        """Fly to the survey start and stop there (not part of the survey or its metrics)."""
        v = self.vehicle
        self._event("phase", f"transit to the start N {xy[0]:.2f} E {xy[1]:.2f}")
        for _ in range(3):  # entered 3 times: the path ends on it, at rest
            self._append(xy, "TRANSIT")
        tol = self.config.mission.start_tolerance_m
        deadline = v.pose.time_s + self.config.mission.transit_timeout_s
        while not self._stopping() and not self._failsafe.is_set():
            p, vel = v.pose.position_ned, v.pose.velocity_ned
            if (
                self.follower.waiting_at_end
                and np.hypot(*(p[:2] - xy)) <= tol
                and float(np.linalg.norm(vel)) <= 0.1
            ):
                return
            if v.pose.time_s > deadline:
                raise LinkError(f"transit to the start did not arrive within {self.config.mission.transit_timeout_s:g} s")
            await v.next_pose(max(1.0, 5 * self.config.link.pose_timeout_s))

    async def _phase_land(self) -> None:
        v = self.vehicle
        self._expect_offboard = False
        if v.autopilot is None or not v.armed:
            self.outcome.landed = v.autopilot is not None and v.landed_state in ("ON_GROUND", "UNDEFINED")
            self.outcome.disarmed = v.autopilot is not None and not v.armed
            return
        if self._failsafe.is_set() and v.heartbeat_age() > self.config.link.heartbeat_timeout_s:
            self._event("failsafe", "link lost: leaving the vehicle to the autopilot's own failsafe")
            return
        self._event("phase", "landing")
        try:
            await v.land()
        except (CommandError, LinkError) as exc:
            self._event("error", f"land command failed: {exc}")
            self.outcome.error = self.outcome.error or f"land command failed: {exc}"
            return
        finally:
            self._streaming = False
        try:
            await v.wait_for(lambda veh: veh.landed_state == "ON_GROUND", self.config.mission.land_timeout_s, "touchdown")
            self.outcome.landed = True
            try:
                await v.wait_for(lambda veh: not veh.armed, self.config.mission.disarm_timeout_s, "auto-disarm")
            except LinkError:
                await v.disarm()
            self.outcome.disarmed = not v.armed
            self._event("phase", "landed and disarmed")
        except (CommandError, LinkError) as exc:
            self._event("error", f"landing: {exc}")
            self.outcome.error = self.outcome.error or f"landing: {exc}"

    # ------------------------------------------------------------------ tasks
    def _append(self, xy, state: str) -> None:
        ned = (float(xy[0]), float(xy[1]), -self._altitude)
        last = self._last_appended
        if state != "TRANSIT" and last is not None and math.dist(last, ned) < 1e-3:
            return  # the same point again (the survey's first waypoint is often its start)
        self._last_appended = ned
        self.follower.append_waypoint(ned)
        self.log.waypoint(ned, state, self._vt() or 0.0)

    def _feed_waypoints(self) -> None:
        """Hand over the next planner waypoint when less than 3 segments of path remain."""
        if self.follower.remaining_segments >= 3.0 or self.waypoints.done:
            return
        wp = self.waypoints.next_waypoint()
        self._state = wp.state
        self._append(wp.xy, wp.state)

    async def _control_loop(self) -> None:
        """One setpoint per pose while streaming; records every tick."""
        v = self.vehicle
        cfg = self.config
        observe = None
        estimator_observe = getattr(self.map_source, "observe", None)
        observe_period = cfg.mission.observe_period_s
        try:
            async for pose in v.poses():
                if not self._streaming:
                    self._prev_t = None
                    self.log.tick(
                        t=pose.time_s,
                        position=pose.position_ned,
                        velocity=pose.velocity_ned,
                        q=pose.q_wxyz,
                        airborne=1.0 if (v.armed and v.landed_state != "ON_GROUND") else 0.0,
                    )
                    continue
                t0 = time.perf_counter_ns()
                t = pose.time_s
                dt = 0.0 if self._prev_t is None else t - self._prev_t
                self._prev_t = t
                if dt < 0.0:  # the vehicle's clock went back (a new time base): restart dt
                    self._event("link", f"vehicle time went back {-dt:.3f} s; control time step restarted")
                    dt = 0.0
                p, vel = pose.position_ned, pose.velocity_ned
                cmd = self.follower.tick(dt, p, vel)
                try:
                    v.send_attitude_target(cmd.quaternion, cmd.thrust, t)
                except SetpointError as exc:  # the guard refused: hover level instead
                    self._event("guard", f"setpoint refused: {exc}")
                    v.send_attitude_target((1.0, 0.0, 0.0, 0.0), self.follower.hover_thrust, t)
                t1 = time.perf_counter_ns()
                latency_us = (time.monotonic() - pose.received_monotonic_s) * 1e6
                # The setpoint is out: plan in the slack before the next pose (the path keeps
                # >= 3 segments ahead of the target, so a waypoint is never needed this tick).
                if self._surveying:
                    self._feed_waypoints()
                if self._surveying and t - self._last_observe_t >= observe_period:
                    self._last_observe_t = t
                    if observe is None:
                        observe = getattr(self.waypoints, "observe", None) or (lambda _xy: None)
                    xy = (float(p[0]), float(p[1]))
                    if observe is not None:
                        observe(xy)
                    if estimator_observe is not None:
                        estimator_observe(xy, t)
                    if self._coverage is not None:
                        self._coverage.stamp_path(np.array([self._last_xy or xy, xy]))
                        self._last_xy = xy
                self.log.tick(
                    t=t,
                    position=p,
                    velocity=vel,
                    q=pose.q_wxyz,
                    target_position=cmd.target_position,
                    target_velocity=cmd.target_velocity,
                    position_error=cmd.position_error,
                    gamma=cmd.gamma,
                    gamma_max=cmd.gamma_max,
                    planner_state=STATE_CODES.get(self._state, 0),
                    u_des=cmd.u_des,
                    rpy=(cmd.roll, cmd.pitch, cmd.yaw),
                    thrust=cmd.thrust,
                    hover_thrust=cmd.hover_thrust,
                    tick_us=(t1 - t0) / 1000.0,
                    latency_us=latency_us,
                    surveying=1.0 if self._surveying else 0.0,
                    streaming=1.0,
                    airborne=1.0,
                )
        except LinkError:
            return  # the vehicle was closed
        except Exception as exc:  # noqa: BLE001 - a bug must not leave the vehicle unattended
            self._control_error = exc
            self._streaming = False
            self.log.event("error", f"control loop stopped: {exc!r}", self._vt())
            self.request_stop("control loop error")

    async def _watchdog(self) -> None:
        """Link health in wall time: stale pose or lost heartbeat -> hold and stop."""
        v = self.vehicle
        link = self.config.link
        while True:
            await asyncio.sleep(0.01)
            if not self._streaming or self._failsafe.is_set():
                continue
            why = None
            mode = getattr(v, "flight_mode", "UNKNOWN")
            if self._expect_offboard and mode == "OFFBOARD":
                self._seen_offboard = True
            if self._expect_offboard and self._seen_offboard and mode not in ("OFFBOARD", "UNKNOWN"):
                # the autopilot took over (e.g. its offboard-loss failsafe): no hold request,
                # which would cancel an autopilot landing; stop and let the land phase land
                self._failsafe.set()
                self._streaming = False
                msg = f"the autopilot left OFFBOARD for {mode}"
                rec = self.log.event("failsafe", msg, self._vt(), action="autopilot",
                                     pose_age_s=v.pose_age(), heartbeat_age_s=v.heartbeat_age())
                self.outcome.failsafes.append(rec)
                self.say(f"[failsafe] {msg}")
                self.request_stop("failsafe: " + msg)
                return
            if v.pose_age() > link.pose_timeout_s:
                why = f"pose stale for {v.pose_age():.2f} s (limit {link.pose_timeout_s:g} s)"
            elif v.heartbeat_age() > link.heartbeat_timeout_s:
                why = f"no heartbeat for {v.heartbeat_age():.2f} s (limit {link.heartbeat_timeout_s:g} s)"
            if why is None:
                continue
            self._failsafe.set()
            self._streaming = False
            rec = self.log.event("failsafe", f"{why}: holding", self._vt(), action="hold",
                                 pose_age_s=v.pose_age(), heartbeat_age_s=v.heartbeat_age())
            self.outcome.failsafes.append(rec)
            self.say(f"[failsafe] {why}: holding")
            self.request_stop("failsafe: " + why)
            try:
                await v.hold()
            except (CommandError, LinkError) as exc:
                self.log.event("failsafe", f"hold request failed: {exc}", self._vt())
            # Wait for the link to come back before the landing phase takes over.
            deadline = time.monotonic() + self.config.mission.recovery_timeout_s
            while time.monotonic() < deadline and (v.pose_age() > link.pose_timeout_s or v.heartbeat_age() > link.heartbeat_timeout_s):
                await asyncio.sleep(0.05)
            return

    async def _map_updates(self) -> None:
        """Poll the map source; a new valid map goes to the planner, a bad one is refused."""
        update = getattr(self.waypoints, "update_map", None)
        while True:
            await asyncio.sleep(self.config.mission.map_poll_period_s)
            try:
                new = self.map_source.poll()
            except Exception as exc:  # noqa: BLE001 - a source must not stop the flight
                self._event("map", f"map source failed: {exc}")
                continue
            err = getattr(self.map_source, "last_error", None)
            if new is None:
                if err and err != getattr(self, "_last_map_error", None):
                    self._last_map_error = err
                    self._event("map", f"map update refused, keeping the previous map: {err}")
                continue
            if update is not None:
                update(new)
            if self._coverage is not None:  # a new map starts a new union (eq. 1.2)
                self._coverage = CoverageRaster(new, self.config.planner.sensor_radius_m)
            self.log.map_used(self._vt() or 0.0, new)
            self._event("map", "new map received")
