"""Waypoint sources the survey can fly: the planner's ``WaypointGenerator`` or a fixed list."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["WaypointSource", "FixedWaypoints"]


class WaypointSource(Protocol):
    """Where to look next (the planner's ``WaypointGenerator`` implements it)."""

    def next_waypoint(self): ...  # -> object with .xy (north, east), .state and .altitude_m (None: the mission's)

    @property
    def done(self) -> bool: ...

    def observe(self, position_xy) -> None:
        """Where the vehicle has been (the coverage planner avoids it)."""

    def observe_pose(self, position_ned, attitude, speed: float = 0.0) -> None:
        """Issue 15: the pose flown (the sensor's footprint from it is what was seen)."""

    def update_map(self, new_map, committed=None) -> None:
        """A new uncertainty map replaces the current one; ``committed``: the last (north, east)
        waypoints already handed to the follower, oldest first, which the new plan continues."""


@dataclass(frozen=True)
class _Waypoint:
    xy: np.ndarray
    state: str = "FIXED"
    altitude_m: float | None = None  # the mission's (issue 15: the planner's may differ per peak)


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

    def observe(self, position_xy) -> None:
        """A fixed list does not depend on where the vehicle has been."""

    def observe_pose(self, position_ned, attitude, speed: float = 0.0) -> None:
        """A fixed list does not depend on what the sensor saw."""

    def update_map(self, new_map, committed=None) -> None:
        """A fixed list does not depend on the map."""
