"""``Mission``: one surveillance flight as a sequence of phases over a ``MissionState``.

The mission owns the context the phases share (vehicle, config, log, the ``Survey``, the
``ControlTick`` and its observers, the ``LinkWatchdog``, the outcome) and runs the phases in
order: CONNECT -> TAKEOFF -> HANDOVER -> SURVEY -> LAND -> DONE. Any phase may end early
(stop request, failsafe); LAND always runs. Failsafes (link, autopilot, envelope) are
recorded once, in ``failsafe()``. Nothing raises out of ``run()`` for a link or autopilot
problem: the outcome says what happened; only ``VehicleNotOurs`` (an armed or airborne vehicle
without ``take_over``) is raised, before anything but the stream requests was sent.
"""

from __future__ import annotations

import asyncio
import math

from companion.config import CompanionConfig
from companion.logs.flightlog import FlightLog
from companion.mavlink_io.errors import CommandError, LinkError
from companion.mission.envelope import Breach
from companion.mission.observers import TickLog
from companion.mission.phases import Connect, Handover, Land, SurveyFlight, Takeoff, VehicleNotOurs
from companion.mission.state import MissionOutcome, MissionState
from companion.mission.survey import Survey
from companion.mission.tick import ControlTick
from companion.mission.watchdog import LinkWatchdog

__all__ = ["Mission"]

_PHASES = {MissionState.CONNECT: Connect, MissionState.TAKEOFF: Takeoff,
           MissionState.HANDOVER: Handover, MissionState.SURVEY: SurveyFlight}


class Mission:
    """One surveillance flight of ``vehicle`` over ``survey`` (see module docstring)."""

    def __init__(self, vehicle, config: CompanionConfig, survey: Survey, log: FlightLog, *,
                 say=print, take_over: bool = False) -> None:
        self.vehicle = vehicle
        self.config = config
        self.survey = survey
        self.log = log
        self.say = say
        self.take_over = take_over
        self.state = MissionState.CONNECT
        self.outcome = MissionOutcome()
        self.stop_reason: str | None = None
        self.stop_event = asyncio.Event()
        self.failsafe_event = asyncio.Event()
        self.hover_parameter: float | None = None
        self.last_appended: tuple[float, float, float] | None = None
        self.waypoint_feed = None
        self.tick = ControlTick(vehicle, converged_m=config.mission.envelope.converged_m,
                                on_breach=self._on_breach, say_event=self._tick_event)
        self.tick.observers.append(TickLog(log, self._planner_state))
        self.watchdog = LinkWatchdog(self)
        self._hold_task: asyncio.Task | None = None

    # ------------------------------------------------------------------ public
    def request_stop(self, reason: str = "stop requested") -> None:
        """End the survey and land (Ctrl-C, SIGTERM); safe to call from a signal handler."""
        if self.stop_reason is None:
            self.stop_reason = reason
        self.stop_event.set()

    async def run(self) -> MissionOutcome:
        """Fly the whole mission; returns the outcome (never raises for link problems)."""
        control = asyncio.create_task(self.tick.run(), name="control")
        watchdog = None
        try:
            while self.state in _PHASES:
                if self.state is MissionState.TAKEOFF and watchdog is None:
                    watchdog = asyncio.create_task(self.watchdog.run(), name="watchdog")
                nxt = await _PHASES[self.state]().run(self)
                self.state = MissionState.LAND if self.stopping() else nxt
        except VehicleNotOurs:
            self.state = MissionState.DONE
            self.survey.close()
            await _cancel(control, watchdog)
            raise
        except (LinkError, CommandError, asyncio.TimeoutError, ValueError) as exc:
            self.outcome.error = str(exc) or type(exc).__name__
            self.event("error", self.outcome.error)
        finally:
            if self.state is not MissionState.DONE:
                await self._finish(control, watchdog)
        return self.outcome

    async def _finish(self, control, watchdog) -> None:
        self.survey.close()
        if self.tick.error is not None and self.outcome.error is None:
            self.outcome.error = f"control loop: {self.tick.error}"
            self.stop_reason = self.stop_reason or "control loop error"
        self.tick.surveying = False
        self.outcome.reason = self.stop_reason or self.outcome.reason
        if watchdog is not None and self.failsafe_event.is_set():
            # hold first, land once the link is back (the watchdog waits for it, bounded by
            # recovery_timeout_s); landing at once would race the hold and its retries
            await _settle(watchdog)
        if self._hold_task is not None:
            await _settle(self._hold_task)
        self.state = MissionState.LAND
        self.state = await Land().run(self)
        self.tick.stop_streaming()
        await _cancel(control, watchdog)

    # ------------------------------------------------------------------ for the phases
    def vehicle_time(self) -> float | None:
        pose = self.vehicle.pose
        return None if pose is None else pose.time_s

    def event(self, kind: str, message: str, **extra) -> dict:
        rec = self.log.event(kind, message, self.vehicle_time(), **extra)
        self.say(f"[{kind}] {message}")
        return rec

    def stopping(self) -> bool:
        return self.stop_event.is_set()

    def append(self, xy, state: str, altitude_m: float | None = None) -> None:
        """Put a waypoint on the follower's path at ``altitude_m`` (None, or not a finite positive
        number: the mission altitude; issue 15, the planner's altitude per peak) and log it; the envelope's ceiling rises
        to stay ``ceiling_margin_m`` above the highest waypoint planned."""
        h = self.config.mission.altitude_m if altitude_m is None else float(altitude_m)
        if not (math.isfinite(h) and h > 0):  # never NaN on the path (the planner clamps; belt and braces)
            h = self.config.mission.altitude_m
        ned = (float(xy[0]), float(xy[1]), -h)
        if self.tick.envelope is not None:
            self.tick.envelope.raise_ceiling(-(h + self.config.mission.envelope.ceiling_margin_m))
        last = self.last_appended
        if state != "TRANSIT" and last is not None and math.dist(last, ned) < 1e-3:
            return  # the same point again (the survey's first waypoint is often its start)
        self.last_appended = ned
        self.tick.follower.append_waypoint(ned)
        self.log.waypoint(ned, state, self.vehicle_time() or 0.0)

    def planner_late(self) -> None:
        """The waypoint buffer ran empty: counted and logged, not a failsafe."""
        self.outcome.planner_late += 1
        self.log.event("planner", "planner late: waypoint buffer empty, the target brakes",
                       self.vehicle_time())

    def failsafe(self, kind: str, message: str, action: str) -> None:
        """Record a failsafe once, stop streaming and end the survey."""
        if self.failsafe_event.is_set():
            return
        self.failsafe_event.set()
        self.tick.stop_streaming()
        v = self.vehicle
        rec = self.log.event("failsafe", message, self.vehicle_time(), action=action,
                             failsafe_kind=kind, pose_age_s=v.pose_age(),
                             heartbeat_age_s=v.heartbeat_age())
        self.outcome.failsafes.append(rec)
        self.say(f"[failsafe] {message}")
        self.request_stop("failsafe: " + message)

    # ------------------------------------------------------------------ internals
    def _on_breach(self, breach: Breach) -> None:
        self.failsafe(breach.kind, f"{breach.detail}: holding, then landing", "hold")
        self._hold_task = asyncio.get_running_loop().create_task(self._hold())

    async def _hold(self) -> None:
        try:
            await self.vehicle.hold()
        except (CommandError, LinkError) as exc:
            self.log.event("failsafe", f"hold request failed: {exc}", self.vehicle_time())

    def _tick_event(self, kind: str, message: str) -> None:
        self.event(kind, message)

    def _planner_state(self) -> str:
        return "NONE" if self.waypoint_feed is None else self.waypoint_feed.state


async def _settle(task) -> None:
    try:
        await task
    except (asyncio.CancelledError, Exception):  # noqa: BLE001
        pass


async def _cancel(*tasks) -> None:
    for task in tasks:
        if task is not None:
            task.cancel()
            await _settle(task)
