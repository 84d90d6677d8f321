"""Quaternion helpers for both ends: Hamilton ``[w, x, y, z]``, body FRD -> local NED.

Plain floats in and out (no numpy) so the hot paths of both ends can call them per frame.
"""

from __future__ import annotations

import math
from typing import Sequence

__all__ = ["quat_from_euler", "euler_from_quat", "unit_quaternion"]


def quat_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion of ZYX (yaw-pitch-roll) Euler angles in radians, FRD -> NED."""
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: Sequence[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians, ZYX convention, of a unit FRD -> NED quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def unit_quaternion(q: Sequence[float], tolerance: float = 1e-3
                    ) -> tuple[float, float, float, float] | None:
    """``q`` normalized, or None when it has a non-finite part or its norm is off 1 by more
    than ``tolerance`` (SPEC §9: such a ``q`` is rejected, never flown)."""
    if len(q) != 4 or not all(math.isfinite(c) for c in q):
        return None
    n = math.sqrt(sum(c * c for c in q))
    if abs(n - 1.0) > tolerance:
        return None
    w, x, y, z = q
    return (w / n, x / n, y / n, z / n)


def yaw_from_quat(q) -> float:
    """The yaw (rad, about NED down) of the Hamilton quaternion ``q`` = (w, x, y, z)."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
