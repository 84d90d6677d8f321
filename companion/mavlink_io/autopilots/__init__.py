"""Autopilot flavours: what differs between autopilots (mode names, take-off, hand-over).

A flavour is one small object implementing ``AutopilotFlavour``; ``Vehicle`` and
``MavsdkVehicle`` hold one and ask it for mode numbers and names, so no autopilot's mode
names appear in the backends' logic or in the mission. PX4 is the one flavour today; a second
one is a new module here plus one line in ``FLAVOURS``.

Roles are the flavour-neutral names the mission uses: ``"external"`` (the companion's
setpoints fly the vehicle: PX4 OFFBOARD), ``"hold"``, ``"land"``, ``"takeoff"``, ``"other"``
and ``"unknown"`` (no HEARTBEAT yet).
"""

from __future__ import annotations

from typing import Protocol

from companion.mavlink_io.autopilots.px4 import Px4

__all__ = ["AutopilotFlavour", "FLAVOURS", "flavour_named", "ROLES"]

ROLES = ("external", "hold", "land", "takeoff", "other", "unknown")


class AutopilotFlavour(Protocol):
    """The contract of an autopilot flavour (see module docstring)."""

    name: str
    #: the parameter holding the autopilot's hover thrust (normalized 0..1), or "" if none
    hover_thrust_param: str
    #: the parameter a take-off without an AMSL target climbs to (metres above home)
    takeoff_altitude_param: str
    #: parameters holding the vehicle's limits: ``VehicleLimits`` field name -> parameter name
    #: (an empty mapping: the autopilot publishes none; the config's values stand)
    limit_params: dict[str, str]

    def encode_mode(self, mode: str) -> tuple[int, int]:
        """(main, sub) custom mode numbers of a mode name for MAV_CMD_DO_SET_MODE."""

    def decode_mode(self, custom_mode: int) -> str:
        """The mode name of a HEARTBEAT ``custom_mode``."""

    def mode_for(self, role: str) -> str:
        """The mode name that plays ``role`` ("external", "hold", "land", "takeoff")."""

    def role_of(self, mode: str) -> str:
        """The role (one of ``ROLES``) a mode name plays."""

    def mode_from_mavsdk(self, flight_mode_name: str) -> str:
        """The mode name of a MAVSDK ``FlightMode`` name ("UNKNOWN" if none)."""


#: name -> flavour class; MAV_AUTOPILOT numbers map here through ``flavour_named``.
FLAVOURS = {"px4": Px4}


def flavour_named(name: str = "px4") -> AutopilotFlavour:
    """A flavour instance by name (``ValueError`` naming the known ones)."""
    try:
        return FLAVOURS[name]()
    except KeyError:
        raise ValueError(f"unknown autopilot flavour {name!r} (known: {', '.join(FLAVOURS)})") from None
