"""The mission's state (an explicit enum) and its outcome."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

__all__ = ["MissionState", "MissionOutcome", "FAILSAFE_KINDS"]

#: what a failsafe record's ``kind`` can be (``failsafe_kind`` in the event)
FAILSAFE_KINDS = ("link", "autopilot", "envelope_vertical", "envelope_horizontal", "geofence",
                  "ceiling", "separation")


class MissionState(enum.Enum):
    """Where the mission is; one phase object runs per state (``phases.py``)."""

    CONNECT = "connect"
    TAKEOFF = "takeoff"
    HANDOVER = "handover"
    SURVEY = "survey"
    LAND = "land"
    DONE = "done"


@dataclass
class MissionOutcome:
    """What happened: the end reason, whether the vehicle ended landed and disarmed, failsafes,
    and which hover thrust the follower started from (``hover_source``: "attitude_target" |
    "parameter" | "config")."""

    reason: str = "not started"
    landed: bool = False
    disarmed: bool = False
    failsafes: list[dict] = field(default_factory=list)
    error: str | None = None
    survey_time_s: float = 0.0
    hover_source: str | None = None
    hover_thrust: float | None = None
    planner_late: int = 0  # times the control tick found the waypoint buffer empty
    map_placement: dict | None = None  # a georeferenced map placed from the vehicle's home
    vehicle_limits: dict | None = None  # the limits read from the autopilot (None: not read)

    @property
    def ok(self) -> bool:
        return self.error is None and not self.failsafes and self.landed and self.disarmed
