"""MANUAL_CONTROL sticks to POSCTL / ALTCTL setpoints, like PX4's FlightTaskManualPosition.

Sticks are normalized (x forward, y right, r yaw: -1..1; z throttle 0..1, 0.5 = hold altitude).
Inside the MPC_HOLD_DZ deadzone an axis holds (position in POSCTL, altitude in both); outside
it the stick sets a velocity: horizontal MPC_VEL_MANUAL in the heading frame, vertical
MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN, yaw rate MPC_MAN_Y_MAX (deg/s).  (PX4's ALTCTL maps the
horizontal sticks to tilt; the stub flies them as velocity too.)
"""

from __future__ import annotations

import math

__all__ = ["stick_velocity"]


def stick_velocity(sticks: tuple, yaw: float, params: dict) -> tuple:
    """((vn, ve) or None, vd or None, yaw rate rad/s) from normalized ``sticks``."""
    x, y, z, r = sticks
    dz = params["MPC_HOLD_DZ"]
    horizontal = None
    if math.hypot(x, y) > dz:
        v = params["MPC_VEL_MANUAL"]
        c, s = math.cos(yaw), math.sin(yaw)
        horizontal = (v * (c * x - s * y), v * (s * x + c * y))
    climb = (z - 0.5) * 2.0
    vertical = None
    if abs(climb) > dz:
        vertical = -climb * (params["MPC_Z_VEL_MAX_UP"] if climb > 0 else params["MPC_Z_VEL_MAX_DN"])
    yaw_rate = math.radians(params["MPC_MAN_Y_MAX"]) * r if abs(r) > dz else 0.0
    return horizontal, vertical, yaw_rate
