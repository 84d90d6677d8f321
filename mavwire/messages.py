"""Message ids with a role on the wire, shared by both ends (common dialect ids).

``PROTECTED``: what can steer a vehicle — setpoints and commands. With signing on, a vehicle
refuses these unsigned (``SigningConfig.require_signed``); a test spoofer forges exactly these.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as _m

__all__ = ["SETPOINTS", "COMMANDS", "PROTECTED"]

SETPOINTS = frozenset({_m.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET,
                       _m.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED,
                       _m.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT})
COMMANDS = frozenset({_m.MAVLINK_MSG_ID_COMMAND_LONG, _m.MAVLINK_MSG_ID_COMMAND_INT})
PROTECTED = SETPOINTS | COMMANDS
