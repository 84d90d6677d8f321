"""The link watchdog: link health in wall time while setpoints stream (SPEC §9).

A pose older than ``link.pose_timeout_s`` or a heartbeat older than
``link.heartbeat_timeout_s``: stop streaming, ask the autopilot to hold, wait (bounded by
``mission.recovery_timeout_s``) for the link to come back so the land phase can land. The
autopilot leaving external control by itself (its offboard-loss failsafe, a pilot) is a
failsafe too, without a hold request (it would cancel an autopilot landing).
"""

from __future__ import annotations

import asyncio
import time

from companion.mavlink_io.errors import CommandError, LinkError

__all__ = ["LinkWatchdog"]


#: the longest wait between two checks (s); each check is an event-loop wake-up (issue 13: at
#: 100 Hz they were ~2 of the loop's ~7 wake-ups per pose at real time, ~90 µs of CPU per pose here)
MAX_PERIOD_S = 0.05


class LinkWatchdog:
    """Runs beside the control tick; reports through ``mission.failsafe(...)``. It checks every
    ``period_s``: by default a fifth of the shorter link timeout, at most ``MAX_PERIOD_S``."""

    def __init__(self, mission, period_s: float | None = None) -> None:
        self.mission = mission
        if period_s is None:
            link = mission.config.link
            period_s = min(MAX_PERIOD_S, link.pose_timeout_s / 5.0, link.heartbeat_timeout_s / 5.0)
        self.period_s = period_s
        self.expect_external = False  # set once the autopilot accepted external control
        self._seen_external = False

    def _link_problem(self) -> str | None:
        v, link = self.mission.vehicle, self.mission.config.link
        if v.pose_age() > link.pose_timeout_s:
            return f"pose stale for {v.pose_age():.2f} s (limit {link.pose_timeout_s:g} s)"
        if v.heartbeat_age() > link.heartbeat_timeout_s:
            return f"no heartbeat for {v.heartbeat_age():.2f} s (limit {link.heartbeat_timeout_s:g} s)"
        return None

    async def run(self) -> None:
        m = self.mission
        v = m.vehicle
        while True:
            await asyncio.sleep(self.period_s)
            if m.failsafe_event.is_set():
                return  # another failsafe (the envelope) took over
            if not m.tick.streaming:
                continue
            role = v.control_role
            if self.expect_external and role == "external":
                self._seen_external = True
            if self.expect_external and self._seen_external and role not in ("external", "unknown"):
                external = v.flavour.mode_for("external")
                m.failsafe("autopilot", f"the autopilot left {external} for {v.flight_mode}", "autopilot")
                return
            why = self._link_problem()
            if why is None:
                continue
            m.failsafe("link", f"{why}: holding", "hold")
            try:
                await v.hold()
            except (CommandError, LinkError) as exc:
                m.log.event("failsafe", f"hold request failed: {exc}", m.vehicle_time())
            deadline = time.monotonic() + m.config.mission.recovery_timeout_s
            while time.monotonic() < deadline and self._link_problem() is not None:
                await asyncio.sleep(0.05)
            return
