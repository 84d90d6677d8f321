"""``FollowerCommand``: what one ``Follower`` tick returns, and the check of its 3-vector inputs."""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["FollowerCommand", "finite_vec3", "tick_inputs"]


class FollowerCommand(NamedTuple):
    """The result of one ``Follower.tick``; angles in radians, NED metres and seconds."""

    quaternion: tuple[float, float, float, float]  # (w, x, y, z), body FRD -> NED
    thrust: float  # normalized 0..1
    roll: float
    pitch: float
    yaw: float
    u_des: tuple[float, float, float]  # desired acceleration after saturation, m/s^2
    target_position: tuple[float, float, float]  # p_d(gamma)
    target_velocity: tuple[float, float, float]
    position_error: float  # ||p - p_d(gamma)||, m (eq. 3.32)
    gamma: float
    gamma_max: float
    waiting_at_end: bool
    hover_thrust: float  # the estimate used for this command
    saturated: bool  # ||u_des|| hit max_acceleration

def finite_vec3(name: str, v) -> tuple[float, float, float]:
    try:
        x, y, z = v
        x, y, z = float(x), float(y), float(z)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected 3 numbers (north, east, down), got {v!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{name}: not finite: {(x, y, z)!r}")
    return (x, y, z)


def tick_inputs(dt, position_ned, velocity_ned, accel_ned=None):
    """A control step's inputs checked at the follower's edge: ``(dt, p, v, a_meas or None)``
    with ``dt`` a finite number of seconds >= 0 and each vector 3 finite numbers."""
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"dt: expected a number of seconds, got {dt!r}") from None
    if not (math.isfinite(dt) and dt >= 0.0):
        raise ValueError(f"dt: expected a finite number of seconds >= 0, got {dt!r}")
    return (dt, finite_vec3("position_ned", position_ned), finite_vec3("velocity_ned", velocity_ned),
            None if accel_ned is None else finite_vec3("accel_ned", accel_ned))
