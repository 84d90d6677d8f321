"""PX4 navigator's mission and RTL logic on local NED targets (pure, simulation time).

Mission items arrive converted to local NED (``NavItem``); ``Navigator.mission_step`` returns the
position target of AUTO.MISSION, like PX4's ``Mission`` / ``MissionBlock``: NAV_TAKEOFF climbs
at the current position until within NAV_MC_ALT_RAD of its altitude; NAV_WAYPOINT is reached
inside its acceptance radius (param2, or NAV_ACC_RAD if 0) and NAV_MC_ALT_RAD vertically, then
held for param1 s; NAV_LAND descends at its position; NAV_RETURN_TO_LAUNCH hands over to RTL;
DO_CHANGE_SPEED sets the cruise speed; other items that are not navigation commands are passed. ``Navigator.rtl_step``: climb to
RTL_RETURN_ALT (if lower) at the current position, fly home at that altitude, land (SPEC §9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["NavItem", "Navigator", "NAV_TAKEOFF", "NAV_WAYPOINT", "NAV_LAND", "NAV_RTL"]

NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 20, 21, 22
DO_CHANGE_SPEED = 178
_NAV = (NAV_WAYPOINT, NAV_RTL, NAV_LAND, NAV_TAKEOFF)


@dataclass(frozen=True)
class NavItem:
    """One mission item: MAV_CMD, NED target (None entries: keep the current value)."""

    seq: int
    command: int
    ned: tuple
    hold_s: float = 0.0
    acceptance_m: float = 0.0
    speed_mps: float = -1.0        # DO_CHANGE_SPEED ground speed (-1: default)


class Navigator:
    """Mission progress and RTL phase; ``params`` is the live PX4 parameter dict."""

    def __init__(self, params: dict):
        self.params = params
        self.items: list = []
        self.current = 0
        self.reached: list = []          # seq of items reached since last drained
        self.speed_change = None         # a DO_CHANGE_SPEED item's speed, for the autopilot
        self.finished = False
        self.landing = False             # the target is a descent at its north/east
        self._arrived_at = None
        self._takeoff_xy = None
        self._land_d = None
        self.rtl_phase = None            # "climb" | "return" | "land"
        self._rtl_alt = 0.0

    # -- mission ----------------------------------------------------------------------------
    def load(self, items: list) -> None:
        """A new mission (upload or clear): start again from item 0."""
        self.items = list(items)
        self.set_current(0)

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: False if out of range."""
        if self.items and not 0 <= seq < len(self.items):
            return False
        self.current = seq
        self.finished = False
        self._arrived_at = None
        self._takeoff_xy = self._land_d = None
        return True

    def mission_step(self, now: float, pos) -> tuple:
        """(target NED, action): action None (fly there), "land", "rtl", or "done"."""
        self.landing = False
        while self.current < len(self.items):
            item = self.items[self.current]
            if item.command not in _NAV:
                if item.command == DO_CHANGE_SPEED:
                    self.speed_change = item.speed_mps
                self._advance()
                continue
            if item.command == NAV_RTL:
                self._advance()
                return pos, "rtl"
            n, e, d = (p if p is not None else c for p, c in zip(item.ned, pos))
            if item.command == NAV_TAKEOFF:
                if self._takeoff_xy is None:
                    self._takeoff_xy = (pos[0], pos[1])
                if abs(pos[2] - d) <= self.params["NAV_MC_ALT_RAD"]:
                    self._advance()
                    continue
                return (self._takeoff_xy[0], self._takeoff_xy[1], d), None
            if item.command == NAV_LAND:     # fly over the land position, then descend
                if self._arrived_at is None and math.hypot(pos[0] - n, pos[1] - e) > min(
                        0.5, self.params["NAV_ACC_RAD"]):
                    if self._land_d is None:
                        self._land_d = pos[2]
                    return (n, e, self._land_d), None
                if self._arrived_at is None:
                    self._arrived_at = now
                self.landing = True
                return (n, e, pos[2]), "land"
            radius = item.acceptance_m if item.acceptance_m > 0 else self.params["NAV_ACC_RAD"]
            inside = (math.hypot(pos[0] - n, pos[1] - e) <= radius
                      and abs(pos[2] - d) <= self.params["NAV_MC_ALT_RAD"])
            if inside and self._arrived_at is None:
                self._arrived_at = now
            if self._arrived_at is not None and now - self._arrived_at >= item.hold_s:
                self._advance()
                continue
            return (n, e, d), None
        self.finished = True
        return pos, "done"

    def landed_on_item(self) -> None:
        """The vehicle touched down on the current NAV_LAND item."""
        if self.current < len(self.items) and self.items[self.current].command == NAV_LAND:
            self._advance()
            self.finished = self.current >= len(self.items)

    def _advance(self) -> None:
        self.reached.append(self.items[self.current].seq)
        self.current += 1
        self._arrived_at = None
        self._takeoff_xy = self._land_d = None

    # -- return to launch -------------------------------------------------------------------
    def rtl_start(self, pos, home_d: float) -> None:
        """Enter RTL at ``pos``; ``home_d`` is the home's down coordinate (0 at home)."""
        self._rtl_alt = min(pos[2], home_d - self.params["RTL_RETURN_ALT"])
        self.rtl_phase = "climb"

    def rtl_step(self, pos) -> tuple:
        """(target NED, landing?) of the current RTL phase; home is north = east = 0."""
        if self.rtl_phase == "climb":
            if pos[2] <= self._rtl_alt + self.params["NAV_MC_ALT_RAD"]:
                self.rtl_phase = "return"
            else:
                return (pos[0], pos[1], self._rtl_alt), False
        if self.rtl_phase == "return":
            if math.hypot(pos[0], pos[1]) <= self.params["NAV_ACC_RAD"] * 0.1 + 0.3:
                self.rtl_phase = "land"
            else:
                return (0.0, 0.0, self._rtl_alt), False
        return (0.0, 0.0, pos[2]), True
