"""A sensor whose footprint depends on the pose: the ``PoseSensor`` contract and attitudes.

Pure numerics. Attitudes are Hamilton quaternions ``[w, x, y, z]`` body FRD -> NED, or
roll, pitch, yaw (rad, ZYX). ``footprint_at`` gives the ``Footprint`` seen from a pose by any
sensor: a ``PoseSensor`` builds it, a pose-independent ``Footprint`` (the ``Disc``) is itself.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from companion.sensor.footprint import Footprint

__all__ = ["PoseSensor", "footprint_at", "rpy_from_quaternion", "rotation_rpy", "max_useful_speed"]


@runtime_checkable
class PoseSensor(Protocol):
    """A sensor model whose ground footprint depends on the pose (altitude, attitude, speed).

    * ``altitude_m``: the survey altitude the model was built for (its default pose);
    * ``max_useful_speed``: the ground speed (m/s) above which detection degrades (the mission
      caps ``v_des`` at it);
    * ``at(altitude_m, rpy, speed)``: the ``Footprint`` seen from that pose, in the map plane
      around the ground point below the vehicle (``rpy`` (3,) radians);
    * ``at_altitude(altitude_m)``: the same model flown at another altitude;
    * ``weights_at(d_north, d_east, edge, altitude_m, rpy, speed)``: ``Footprint.weights`` for
      many poses at once (``altitude_m``, ``speed`` (...), ``rpy`` (..., 3) broadcasting with
      the offsets' leading axes), the score's stamp of a flown trajectory;
    * ``reach_at(altitude_m, rpy)``: the farthest ground distance seen from any of those poses;
    * ``looks``: ``passes`` or ``best``, how its looks at a point add up (``sensor.looks``).
    """

    @property
    def looks(self) -> str: ...

    @property
    def altitude_m(self) -> float: ...

    @property
    def max_useful_speed(self) -> float: ...

    def at(self, altitude_m: float, rpy, speed: float = 0.0) -> Footprint: ...

    def at_altitude(self, altitude_m: float) -> "PoseSensor": ...

    def weights_at(self, d_north, d_east, edge: float, altitude_m, rpy, speed) -> np.ndarray: ...

    def reach_at(self, altitude_m, rpy) -> float: ...


def rpy_from_quaternion(q_wxyz) -> np.ndarray:
    """Roll, pitch, yaw (rad, ZYX) of the Hamilton quaternion(s) ``[w, x, y, z]`` (..., 4)."""
    q = np.asarray(q_wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation_rpy(roll, pitch, yaw) -> np.ndarray:
    """Body FRD -> NED rotation matrices R = Rz(yaw) Ry(pitch) Rx(roll), shape (..., 3, 3)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    r0 = np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1)
    r1 = np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1)
    r2 = np.stack([-sp, cp * sr, cp * cr], -1)
    return np.stack([r0, r1, r2], -2)


def footprint_at(sensor, altitude_m: float, rpy=(0.0, 0.0, 0.0), speed: float = 0.0) -> Footprint:
    """The footprint seen from a pose: ``sensor.at(...)`` for a ``PoseSensor``, else the
    (pose-independent) footprint itself."""
    if isinstance(sensor, PoseSensor):
        return sensor.at(altitude_m, rpy, speed)
    if isinstance(sensor, Footprint):
        return sensor
    raise TypeError(f"not a sensor footprint: {sensor!r}")


def max_useful_speed(sensor) -> float:
    """The sensor's useful ground speed (m/s); infinite for a pose-independent footprint."""
    return float(sensor.max_useful_speed) if isinstance(sensor, PoseSensor) else float("inf")
