"""``FollowerCommand``: what one ``Follower`` tick returns, and the check of its 3-vector inputs."""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["FollowerCommand", "finite_vec3"]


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
