"""The mission's phases, one small class each (PX4 flight-task shape: ``async run(mission)``).

``Connect`` (autopilot, pose stream, ownership, hover parameter, the planner built and checked
on the ground), ``Takeoff``, ``Handover`` (the hover thrust measured, the autopilot's own last
command streamed back to it, external control, then the follower's blend from that command
and the envelope),
``SurveyFlight`` (transit to the start, then the survey until an end condition) and ``Land``.
Each returns the next ``MissionState``. Link and autopilot problems raise ``LinkError`` /
``CommandError``; the mission turns them into the outcome.
"""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np

from companion.follower import Follower
from companion.follower.yaw import yaw_planner
from companion.mavlink_io.errors import CommandError, LinkError
from companion.mission.airspace import AirspaceFeed, clear_landing, fly_legs, wait_for_column
from companion.mission.connect_reads import place_from_home, read_limits
from companion.mission.envelope import Envelope
from companion.mission.observers import SurveyFeed, WaypointFeed
from companion.mission.state import MissionState

__all__ = ["Connect", "Takeoff", "Handover", "SurveyFlight", "Land", "VehicleNotOurs"]

_HOVER_RANGE = (0.05, 0.95)


class VehicleNotOurs(Exception):
    """The vehicle is armed or airborne and ``--take-over`` was not given (exit 2)."""


def _pose_timeout(m) -> float:
    return max(1.0, 5 * m.config.link.pose_timeout_s)


async def _unless_stopped(m, coro) -> bool:
    """Await ``coro`` unless a stop is requested first (then cancel it); True if it ran."""
    task = asyncio.ensure_future(coro)
    stop = asyncio.ensure_future(m.stop_event.wait())
    try:
        await asyncio.wait({task, stop}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        stop.cancel()
    if task.done():
        task.result()  # re-raise the connect error
        return True
    task.cancel()
    try:
        await task
    except (asyncio.CancelledError, Exception):  # noqa: BLE001
        pass
    return False


class Connect:
    async def run(self, m) -> MissionState:
        v = m.vehicle
        m.event("phase", "connect: waiting for the autopilot")
        if not await _unless_stopped(m, v.connect(m.config.link.connect_timeout_s)):
            return MissionState.LAND  # Ctrl-C before an autopilot was found
        m.event("phase", f"autopilot found (system {v.autopilot[0]}, component {v.autopilot[1]})")
        for _ in range(10):  # a healthy pose stream: several poses in a row
            await v.next_pose(_pose_timeout(m))
        p = v.pose.position_ned
        m.event("phase", f"pose stream healthy at N {p[0]:.2f} E {p[1]:.2f} D {p[2]:.2f}")
        if m.survey.airspace is not None:  # a fleet member: the others hear where it is from now on
            m.tick.observers.append(AirspaceFeed(m.survey.airspace))
        busy = v.armed or v.landed_state in ("IN_AIR", "TAKEOFF", "LANDING")
        if busy and not m.take_over:
            raise VehicleNotOurs(
                f"the vehicle is {'armed' if v.armed else 'disarmed'} and "
                f"{v.landed_state.lower()}: refusing to take it over without --take-over")
        m.hover_parameter = await self._hover_parameter(m)
        if m.config.mission.read_vehicle_limits:
            await read_limits(m)
        if m.survey.pending_map is not None:
            await place_from_home(m)
        m.survey.prepare(p[:2])  # the planner, built and checked on the ground
        m.event("phase", f"survey planned from N {m.survey.start[0]:.2f} E {m.survey.start[1]:.2f}")
        return MissionState.TAKEOFF

    async def _hover_parameter(self, m) -> float | None:
        name = m.vehicle.flavour.hover_thrust_param
        if not name:
            return None
        try:
            value = await m.vehicle.read_param(name, timeout_s=0.5)
        except (CommandError, LinkError, asyncio.TimeoutError) as exc:
            m.event("vehicle", f"{name} not read ({exc}); hover thrust from elsewhere")
            return None
        if not (math.isfinite(value) and _HOVER_RANGE[0] <= value <= _HOVER_RANGE[1]):
            m.event("vehicle", f"{name} = {value!r} is not a plausible hover thrust; ignored")
            return None
        return value


class Takeoff:
    async def run(self, m) -> MissionState:
        v = m.vehicle
        cfg = m.config.mission
        if cfg.start_mode == "airborne":
            if not (v.armed and v.landed_state == "IN_AIR"):
                raise LinkError(
                    f"start_mode airborne, but the vehicle is {'armed' if v.armed else 'disarmed'} "
                    f"and {v.landed_state.lower()}")
            m.event("phase", "taking over a vehicle in the air")
            if m.survey.airspace is not None:
                m.survey.airspace.set_stage("airborne")
            return MissionState.HANDOVER
        if m.survey.airspace is not None and not await wait_for_column(m, m.survey.airspace):
            return MissionState.LAND  # stopped while it waited on the ground
        alt = cfg.altitude_m
        m.event("phase", f"arming and taking off to {alt:.2f} m")
        await v.arm()
        await v.takeoff(alt)

        def climbed(veh) -> bool:
            p = veh.pose
            return p is not None and abs(p.position_ned[2] + alt) <= 0.05 and abs(p.velocity_ned[2]) < 0.1

        deadline = time.monotonic() + cfg.takeoff_timeout_s
        while not climbed(v):
            if m.stopping():
                return MissionState.LAND
            if time.monotonic() > deadline:
                raise LinkError(f"takeoff did not reach {alt:.2f} m within {cfg.takeoff_timeout_s:g} s")
            await v.next_pose(_pose_timeout(m))
        m.event("phase", f"airborne at {-v.pose.position_ned[2]:.2f} m ({v.flight_mode})")
        return MissionState.HANDOVER


class Handover:
    """Hover thrust from the vehicle, then external control without a jump (issue 11)."""

    async def run(self, m) -> MissionState:
        v = m.vehicle
        cfg = m.config
        hover, source = await self._hover(m)
        m.outcome.hover_source, m.outcome.hover_thrust = source, hover
        m.event("vehicle", f"hover thrust {hover:.3f} from {source}")
        f = Follower(cfg.follower, mass_kg=cfg.vehicle.mass_kg, hover_thrust=hover, yaw_planner=yaw_planner(cfg, v.pose.q_wxyz))
        f.yaw_peak = m.survey.highest_peak() if cfg.sensor.yaw_mode == "peak" else None
        p = v.pose.position_ned
        f.append_waypoint((float(p[0]), float(p[1]), -cfg.mission.altitude_m))
        last = v.last_attitude_target()
        if last is not None and v.pose.time_s - last.time_s <= 1.0:
            m.tick.hold(last.q_wxyz, last.thrust)
        else:  # no recent command seen: continue from the attitude flown and the hover thrust
            m.tick.hold(tuple(float(c) for c in v.pose.q_wxyz), hover)
        m.tick.follower = f
        m.tick.start_streaming(v.pose)  # dry ticks on the pose first: the first answer is not late
        t0 = v.pose.time_s  # the autopilot wants the stream before the switch (> 2 Hz)
        while v.pose.time_s - t0 < 0.5:
            await v.next_pose(_pose_timeout(m))
        m.event("phase", "setpoints streaming; handing over to external control")
        await v.start_external_control()
        m.tick.release(cfg.mission.handover_blend_s)
        m.watchdog.expect_external = True
        m.tick.envelope = self._envelope(m)
        m.event("phase", v.flavour.mode_for("external"))  # e.g. "OFFBOARD" (scripts wait for it)
        # The hand-over ends when the blend does: hover in place until the follower's command
        # is sent as it is (a survey started meanwhile would be flown with a diluted command).
        deadline = v.pose.time_s + cfg.mission.handover_blend_s + 1.0
        while not m.tick.handover_done and v.pose.time_s < deadline and not m.stopping():
            await v.next_pose(_pose_timeout(m))
        return MissionState.SURVEY

    async def _hover(self, m) -> tuple[float, str]:
        v = m.vehicle
        t0 = v.pose.time_s
        while v.pose.time_s - t0 < m.config.mission.hover_sample_s:
            await v.next_pose(_pose_timeout(m))
        sample = v.mean_commanded_thrust(t0)
        if sample is not None and sample[1] >= 3 and _HOVER_RANGE[0] <= sample[0] <= _HOVER_RANGE[1]:
            return sample[0], "attitude_target"
        if m.hover_parameter is not None:
            return m.hover_parameter, "parameter"
        return min(max(m.config.vehicle.hover_thrust, _HOVER_RANGE[0]), _HOVER_RANGE[1]), "config"

    def _envelope(self, m) -> Envelope:
        e = m.config.mission.envelope
        umap = m.survey.umap
        return Envelope(vertical_m=e.vertical_m, horizontal_m=e.horizontal_m,
                        ceiling_down_m=-(m.config.mission.altitude_m + e.ceiling_margin_m),
                        bounds=None if umap is None else umap.bounds,
                        geofence_margin_m=e.geofence_margin_m, separation=m.survey.separation)


class SurveyFlight:
    async def run(self, m) -> MissionState:
        v = m.vehicle
        cfg = m.config.mission
        survey = m.survey
        start = survey.start
        if (survey.start_xy is not None
                and np.hypot(*(v.pose.position_ned[:2] - start)) > cfg.start_tolerance_m):
            await self._transit(m, start)
            if m.stopping() or m.failsafe_event.is_set():
                return MissionState.LAND
        f = m.tick.follower
        # The survey path starts on the start point itself: the measured position a few cm
        # off would put a kink between the first two control points.
        f.reset(clear_path=True)
        m.last_appended = None
        m.append((float(start[0]), float(start[1])), "START")
        feed = WaypointFeed(f, survey.take, survey.exhausted, m.append, m.planner_late)
        m.waypoint_feed = feed
        m.tick.observers += [feed, SurveyFeed(survey.observe_pose, cfg.observe_period_s)]
        t_start = v.pose.time_s
        m.tick.surveying = True
        m.event("phase", f"survey for up to {cfg.duration_s:g} s")
        try:
            while not m.stopping() and not m.failsafe_event.is_set() and m.tick.error is None:
                survey.drain(v.pose.time_s, m.event)
                if survey.error is not None:
                    m.outcome.error = f"planner: {survey.error}"
                    m.event("error", m.outcome.error)
                    break
                if v.pose.time_s - t_start >= cfg.duration_s:
                    m.stop_reason = m.stop_reason or "duration reached"
                    break
                if survey.exhausted() and f.waiting_at_end:
                    m.stop_reason = m.stop_reason or "waypoints done"
                    break
                if survey.coverage is not None and survey.covered_fraction() >= cfg.target_score:
                    m.stop_reason = m.stop_reason or f"target score {cfg.target_score:g} reached"
                    break
                try:
                    await asyncio.wait_for(m.stop_event.wait(), 0.05)
                except asyncio.TimeoutError:
                    pass
        finally:
            m.tick.surveying = False
            survey.close()
            m.outcome.survey_time_s = float(v.pose.time_s - t_start)
        m.event("phase", f"survey ended: {m.stop_reason or 'failsafe'} after {m.outcome.survey_time_s:.1f} s")
        return MissionState.LAND

    async def _transit(self, m, xy) -> None:
        """Fly to the survey start and stop there (not part of the survey or its metrics)."""
        v = m.vehicle
        cfg = m.config.mission
        m.event("phase", f"transit to the start N {xy[0]:.2f} E {xy[1]:.2f}")
        air = m.survey.airspace
        if air is not None:  # a fleet member: legs that keep the others' committed paths clear
            await fly_legs(m, air, xy, timeout_s=cfg.transit_timeout_s)
            air.set_stage("airborne")  # the survey's committed path from now on
            return
        for _ in range(3):  # entered 3 times: the path ends on it, at rest
            m.append(xy, "TRANSIT")
        deadline = v.pose.time_s + cfg.transit_timeout_s
        f = m.tick.follower
        while not m.stopping() and not m.failsafe_event.is_set():
            p, vel = v.pose.position_ned, v.pose.velocity_ned
            if (f.waiting_at_end and np.hypot(*(p[:2] - xy)) <= cfg.start_tolerance_m
                    and float(np.linalg.norm(vel)) <= 0.1):
                return
            if v.pose.time_s > deadline:
                raise LinkError(f"transit to the start did not arrive within {cfg.transit_timeout_s:g} s")
            await v.next_pose(_pose_timeout(m))


class Land:
    async def run(self, m) -> MissionState:
        v = m.vehicle
        cfg = m.config
        m.watchdog.expect_external = False
        if m.survey.airspace is not None and (v.autopilot is None or not v.armed):
            m.survey.airspace.set_stage("landed")  # on the ground for good: nobody waits for it
        if v.autopilot is None or not v.armed:
            m.outcome.landed = v.autopilot is not None and v.landed_state in ("ON_GROUND", "UNDEFINED")
            m.outcome.disarmed = v.autopilot is not None and not v.armed
            return MissionState.DONE
        if m.failsafe_event.is_set() and v.heartbeat_age() > cfg.link.heartbeat_timeout_s:
            m.event("failsafe", "link lost: leaving the vehicle to the autopilot's own failsafe")
            return MissionState.DONE
        air = m.survey.airspace
        if air is not None and m.tick.streaming and m.tick.follower is not None and not m.failsafe_event.is_set():
            await clear_landing(m, air)  # the path given out flown out, then no member within the clearance
        m.event("phase", "landing")
        m.tick.envelope = None  # the autopilot flies the descent, also before its (late) ACK
        if air is not None:  # its committed path: where it lands (not the survey's waypoints never flown)
            air.set_stage("landing", [v.pose.position_ned[:2]])
        try:
            await v.land()
        except (CommandError, LinkError) as exc:
            m.event("error", f"land command failed: {exc}")
            m.outcome.error = m.outcome.error or f"land command failed: {exc}"
            return MissionState.DONE
        finally:
            m.tick.stop_streaming()
        try:
            await v.wait_for(lambda veh: veh.landed_state == "ON_GROUND", cfg.mission.land_timeout_s, "touchdown")
            m.outcome.landed = True
            if air is not None:
                air.set_stage("landed", [v.pose.position_ned[:2]])
            try:
                await v.wait_for(lambda veh: not veh.armed, cfg.mission.disarm_timeout_s, "auto-disarm")
            except LinkError:
                await v.disarm()
                try:  # the HEARTBEAT that shows it
                    await v.wait_for(lambda veh: not veh.armed, 2.0, "disarmed")
                except LinkError:
                    pass
            m.outcome.disarmed = not v.armed
            m.event("phase", "landed and disarmed")
        except (CommandError, LinkError) as exc:
            m.event("error", f"landing: {exc}")
            m.outcome.error = m.outcome.error or f"landing: {exc}"
        return MissionState.DONE
