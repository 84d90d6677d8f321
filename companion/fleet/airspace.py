"""``FleetAirspace``: the fleet's separation outside the survey (issue 18, sixth pass).

The survey's planner keeps the others' committed paths clear (``source.FleetWaypoints``); the
take-off, the transit to the survey's start, the phase after the survey and the landing are the
mission's, and this object gives them the fleet's rules, decided from the fleet's messages (the
``FleetNode`` knows every live member's last position in the shared frame, its committed path
and its stage flags):

* **where it is**: ``locate(position_ned)`` (every pose, from the connect phase on) puts the
  vehicle's own position — altitude included — and its stage on the wire (``FleetNode.locate``);
  before, a member told the others its survey's start at its layer's altitude until its survey
  began, so nobody knew where a member on the ground or climbing was;
* **take-off** (``takeoff``): the column is the disc of ``min_separation_m +
  separation_buffer_m`` round the vehicle; it waits *on the ground, before arming* (PX4 disarms
  a vehicle armed and left on the ground after ``COM_DISARM_PRFLT``, 10 s by default, and an
  armed vehicle waiting is spinning its propellers next to another) while an airborne member is
  in it, or a member of a lower id still on the ground is (the lower id goes first: with one
  home every member stands in every other's column); a member that has landed for good
  (``FLAG_GROUNDED | FLAG_LEAVING``) is not waited for. When clear it *claims* the column
  (``FLAG_CLAIM``) for ``CLAIM_PERIODS`` publish periods and checks again (a lower id that
  decided at the same moment wins; the higher id drops its claim), then goes;
* **legs** (``leg``): the transit and the moves before landing are legs of at most
  ``LEG_M`` decided with ``separation.deconflict_step`` against the others' points and
  committed paths, as the survey's waypoints are;
* **landing** (``landing_step``): it descends only when no other live member (airborne or on
  the ground) is within the clearance horizontally; else it steps away from the nearest (or
  holds where it is when no heading keeps the clearance), so it never descends through a layer
  where another member is within the horizontal minimum.

``stage``: ``ground`` (waiting), ``claim``, ``airborne``, ``landing``, ``landed``; all calls may
come from the mission's thread while the fleet's runner steps the node (the node locks).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from companion.fleet.messages import FLAG_CLAIM, FLAG_GROUNDED, FLAG_LEAVING
from companion.fleet.separation import deconflict_step

__all__ = ["FleetAirspace", "FLAG_GROUNDED", "FLAG_CLAIM", "CLAIM_PERIODS", "LEG_M", "STAGES"]

CLAIM_PERIODS = 3.0  # publish periods a claim stands before the take-off (a lower id's claim has arrived by then)
LEG_M = 1.0  # a leg of the transit or of a move before landing (the survey's deconflict_step leg)
STAGES = {"ground": FLAG_GROUNDED, "claim": FLAG_GROUNDED | FLAG_CLAIM, "airborne": 0,
          "landing": FLAG_LEAVING, "landed": FLAG_GROUNDED | FLAG_LEAVING}


class FleetAirspace:
    """A fleet member's rules outside the survey (module docstring); ``node`` a ``FleetNode``."""

    def __init__(self, node, *, min_separation_m: float, separation_buffer_m: float) -> None:
        self.node = node
        self.clearance_m = float(min_separation_m) + float(separation_buffer_m)
        self.stage = "ground"
        self._plan = None  # the committed path outside the survey (transit, before landing), or None
        self._claim_at: float | None = None
        self._lock = threading.Lock()
        self._last = np.zeros(3)  # where it is: its home (local origin) until the first pose
        node.locate(self._last, STAGES["ground"])  # on the ground, not a flyer, from the first message on

    # -- what the others hear ----------------------------------------------------------------
    def locate(self, position_ned) -> None:
        """The vehicle's own position (local NED) now: to the wire with the stage's flags."""
        p = np.asarray(position_ned, dtype=float).reshape(3)
        if np.all(np.isfinite(p)):
            with self._lock:
                self._last = p
                self.node.locate(p, STAGES[self.stage], self._plan)

    def set_stage(self, stage: str, plan=None) -> None:
        """The mission's stage (``STAGES``) and the committed path it flies outside the survey
        (None: the survey's own, ``FleetNode.set_plan``)."""
        if stage not in STAGES:
            raise ValueError(f"unknown stage {stage!r}")
        with self._lock:
            self.stage = stage
            self._plan = None if plan is None else np.asarray(plan, dtype=float).reshape(-1, 2)
            self.node.locate(self._last, STAGES[stage], self._plan)  # the new stage on the wire at once

    # -- take-off ----------------------------------------------------------------------------
    def column_blocker(self, position_ned) -> str | None:
        """Why the column over ``position_ned`` is not this member's to climb now, or None."""
        me = self.node.vehicle_id
        xy = np.asarray(position_ned, dtype=float).reshape(3)[:2]
        for p in sorted(self.node.live_peers(), key=lambda q: q.vehicle_id):
            d = math.hypot(p.position_ned[0] - xy[0], p.position_ned[1] - xy[1])
            if d >= self.clearance_m:
                continue
            grounded = bool(p.flags & FLAG_GROUNDED)
            if not grounded:
                return f"member {p.vehicle_id} airborne in the column ({d:.2f} m away, clearance {self.clearance_m:g} m)"
            if not p.flags & FLAG_LEAVING and p.vehicle_id < me:
                return f"member {p.vehicle_id} (a lower id) on the ground takes off first ({d:.2f} m away)"
        return None

    def takeoff(self, position_ned) -> str | None:
        """None when this member may arm and take off now, else why it waits (module
        docstring: settled, the column clear, a claim that stood ``CLAIM_PERIODS``)."""
        node = self.node
        if not node.settled:
            self.set_stage("ground")
            return "hearing the fleet first"
        why = self.column_blocker(position_ned)
        now = node.now_s
        if why is not None:
            self._claim_at = None
            self.set_stage("ground")
            return why
        if self._claim_at is None:
            self._claim_at = now
            self.set_stage("claim")  # on the wire at the next publication
            return "claiming the column"
        if now - self._claim_at < CLAIM_PERIODS / node.cfg.publish_rate_hz:
            return "claiming the column"
        self.set_stage("airborne")
        return None

    # -- legs and landing --------------------------------------------------------------------
    def leg(self, prev_xy, goal_xy, bounds=None) -> np.ndarray:
        """The next point from ``prev_xy`` toward ``goal_xy``: at most ``LEG_M`` along the way,
        turned or held by ``deconflict_step`` so the leg keeps the clearance from the others'
        points and committed paths."""
        a = np.asarray(prev_xy, dtype=float).reshape(2)
        g = np.asarray(goal_xy, dtype=float).reshape(2)
        d = math.hypot(*(g - a))
        target = g if d <= LEG_M else a + (g - a) * (LEG_M / d)
        return deconflict_step(a, target, self.node.others_points(), self.clearance_m, bounds,
                               paths=self.node.others_segments())

    def nearest_xy(self, position_ned) -> tuple[float, int] | None:
        """(horizontal m, id) of the nearest live member, airborne or on the ground, or None."""
        xy = np.asarray(position_ned, dtype=float).reshape(3)[:2]
        best = None
        for p in self.node.live_peers():
            d = math.hypot(p.position_ned[0] - xy[0], p.position_ned[1] - xy[1])
            if best is None or d < best[0]:
                best = (d, p.vehicle_id)
        return best

    def landing_step(self, position_ned, bounds=None) -> np.ndarray | None:
        """None when this member may descend where it is (no live member within the clearance
        horizontally); else the next point of its move away from the nearest (its own point
        when it holds)."""
        near = self.nearest_xy(position_ned)
        if near is None or near[0] >= self.clearance_m:
            return None
        xy = np.asarray(position_ned, dtype=float).reshape(3)[:2]
        peer = {p.vehicle_id: p for p in self.node.live_peers()}.get(near[1])
        if peer is None:
            return None
        away = xy - np.asarray(peer.position_ned[:2], dtype=float)
        n = math.hypot(*away)
        away = away / n if n > 1e-9 else np.array([0.0, 1.0])
        goal = xy + away * min(LEG_M, self.clearance_m - near[0] + 0.25)
        return deconflict_step(xy, goal, self.node.others_points(), self.clearance_m, bounds,
                               paths=self.node.others_segments())
