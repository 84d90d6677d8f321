"""Who controls the vehicle: one companion at a time while it is armed (issue 14).

The stub remembers the *controlling source* -- system id, component id and the UDP address its
frames come from -- that armed the vehicle or switched it into OFFBOARD.  While the vehicle is
armed, commands that change its state (``STATE_COMMANDS``: arm/disarm, set mode, takeoff, land,
RTL, reposition, mission start) from any other source are answered COMMAND_ACK
MAV_RESULT_DENIED with a warning STATUSTEXT "vehicle controlled by system S component C", and
offboard setpoints from another source are dropped (counter ``other_controller``).  Read-only
traffic (parameter reads, mission download, heartbeats, message requests, ...) stays open to
anyone.  Once the vehicle is disarmed (by command, landing or preflight timeout) control is free
again.  A force-disarm (ARM_DISARM param1 = 0, param2 = 21196: a GCS kill, which PX4 accepts
from any link) is never refused.  A vehicle armed without a command (sticks) has no controller
until a source's arm or OFFBOARD switch is accepted.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.autopilot import MAV_RESULT, Mode

__all__ = ["Ownership", "STATE_COMMANDS", "FORCE_DISARM_MAGIC"]

M = mavlink2
FORCE_DISARM_MAGIC = 21196
#: commands that change the vehicle's state: only the controlling source's while armed
STATE_COMMANDS = frozenset((
    M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_NAV_TAKEOFF,
    M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, M.MAV_CMD_DO_REPOSITION,
    M.MAV_CMD_MISSION_START))
#: accepted commands that make their source the controller (arming, entering OFFBOARD)
_CLAIMS = frozenset((M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_DO_SET_MODE))
_WARNING = M.MAV_SEVERITY_WARNING


def is_force_disarm(cmd: int, p) -> bool:
    """ARM_DISARM with param1 = 0 (disarm) and param2 = 21196 (force)."""
    return (cmd == M.MAV_CMD_COMPONENT_ARM_DISARM and math.isfinite(p[0]) and round(p[0]) == 0
            and math.isfinite(p[1]) and round(p[1]) == FORCE_DISARM_MAGIC)


class Ownership:
    """The controlling source of one ``StubServer`` and the refusals it caused."""

    def __init__(self, server):
        self.server = server
        self._owner: tuple | None = None   # (system id, component id, (host, port))
        self.refused_setpoints = 0         # counter ``other_controller``
        self.refused_commands = 0          # counter ``other_controller_commands``

    @property
    def controller(self) -> tuple | None:
        """(system id, component id, (host, port)) in control, or None (free)."""
        if self._owner is not None and not self.server.sim.autopilot.armed:
            self._owner = None             # disarmed: control is free again
        return self._owner

    def source(self, msg) -> tuple:
        addr = getattr(self.server, "rx_addr", None)
        return (msg.get_srcSystem(), msg.get_srcComponent(),
                tuple(addr) if addr is not None else None)

    def _foreign(self, msg) -> tuple | None:
        """The controller if ``msg`` comes from another source, else None."""
        owner = self.controller
        if owner is None or self.source(msg) == owner:
            return None
        return owner

    def refuse_command(self, msg, cmd: int, p) -> int | None:
        """MAV_RESULT_DENIED (and a STATUSTEXT) if another source controls the vehicle."""
        if cmd not in STATE_COMMANDS or is_force_disarm(cmd, p):
            return None
        owner = self._foreign(msg)
        if owner is None:
            return None
        self.refused_commands += 1
        text = f"vehicle controlled by system {owner[0]} component {owner[1]}"
        self.server.sim.autopilot.statustext.append((_WARNING, text))   # sent after the ACK
        return MAV_RESULT["DENIED"]

    def accepted(self, msg, cmd: int) -> None:
        """An accepted command: arming or entering OFFBOARD makes its source the controller."""
        if cmd not in _CLAIMS:
            return
        ap = self.server.sim.autopilot
        if ap.armed and (cmd == M.MAV_CMD_COMPONENT_ARM_DISARM or ap.mode == Mode.OFFBOARD):
            self._owner = self.source(msg)

    def allow_setpoint(self, msg) -> bool:
        """False (counted) for a setpoint from another source while one controls the vehicle."""
        if self._foreign(msg) is None:
            return True
        self.refused_setpoints += 1
        return False
