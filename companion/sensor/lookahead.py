"""Plan the footprint's path, not the vehicle's (issue 15): a forward-pitched camera sees
ground ``d`` metres ahead of the vehicle (its look-ahead), so a path planned for the vehicle
puts the footprint ``d`` ahead of every point of it. Pure numerics.

**choice**: the look-ahead ``d`` is the forward offset of the centroid of the detection
weights flown level, yaw 0 (``look_ahead``). ``Centred(camera)`` is the camera with its
footprint moved back by ``d`` along the heading (its detection centroid under the ground
point): a planner given it plans where the *footprint* goes. ``vehicle_path(path, d)`` is
the path the vehicle must fly, nose along its path, for its footprint ``d`` ahead to trace
``path``: the vehicle is the footprint's trailer on a stick of length ``d``, ``v' = ((f -
v) . f') (f - v) / d^2`` (the heading ``T(v) = (f - v) / d``; a tractrix), integrated along
``path``: exact on straight legs, on a circle of radius ``r > d`` it settles on the concentric
circle of radius ``sqrt(r^2 - d^2)``; where the footprint turns tighter than that the vehicle
would have to back up and stops instead (the footprint's path is then only approximated).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["look_ahead", "Centred", "vehicle_path"]


def look_ahead(footprint, samples: int = 201) -> float:
    """Forward offset (m) of the detection-weighted centroid of ``footprint`` (yaw 0: north)."""
    r = float(footprint.reach)
    x = np.linspace(-r, r, samples)
    w = footprint.weights(x[:, None], x[None, :], x[1] - x[0])
    total = float(w.sum())
    if not total > 0:
        raise ValueError("the footprint sees nothing: no look-ahead")
    return float((w.sum(axis=1) * x).sum() / total)


class _Shifted:
    """A ``Footprint`` moved back by ``d`` m along the heading ``yaw`` (rad)."""

    def __init__(self, view, d: float, yaw: float = 0.0):
        self.view, self.d, self.yaw = view, float(d), float(yaw)

    @property
    def reach(self) -> float:
        return float(self.view.reach) + abs(self.d)

    @property
    def swath(self) -> float:
        return float(self.view.swath)

    @property
    def area(self) -> float:
        return float(self.view.area)

    def weights(self, d_north, d_east, edge: float) -> np.ndarray:
        return self.view.weights(np.asarray(d_north) + self.d * math.cos(self.yaw),
                                 np.asarray(d_east) + self.d * math.sin(self.yaw), edge)

    def swept(self, d_north, d_east, segment) -> np.ndarray:
        """Along ``segment`` the heading is the segment's: moved back along it."""
        seg = np.asarray(segment, dtype=float)
        L = np.maximum(np.hypot(seg[..., 0], seg[..., 1]), 1e-12)
        return self.view.swept(np.asarray(d_north) + self.d * seg[..., 0] / L,
                               np.asarray(d_east) + self.d * seg[..., 1] / L, segment)


class Centred(_Shifted):
    """A ``PoseSensor`` (a ``Camera``) with its footprint moved back by its look-ahead along
    the heading (module docstring); ``at_altitude`` recomputes the look-ahead, a pose at
    another altitude (``at``, ``weights_at``) scales it linearly (the geometry's part)."""

    def __init__(self, sensor):
        super().__init__(sensor, look_ahead(sensor), 0.0)
        self.sensor = sensor

    def __repr__(self) -> str:
        return f"Centred({self.sensor!r}, look-ahead {self.d:.3f} m)"

    @property
    def looks(self) -> str:
        return self.sensor.looks

    @property
    def altitude_m(self) -> float:
        return self.sensor.altitude_m

    @property
    def max_useful_speed(self) -> float:
        return self.sensor.max_useful_speed

    def _d(self, altitude_m):
        return self.d * np.asarray(altitude_m, dtype=float) / float(self.sensor.altitude_m)

    def at(self, altitude_m: float, rpy=(0.0, 0.0, 0.0), speed: float = 0.0):
        return _Shifted(self.sensor.at(altitude_m, rpy, speed), float(self._d(altitude_m)), float(np.asarray(rpy)[2]))

    def at_altitude(self, altitude_m: float) -> "Centred":
        return Centred(self.sensor.at_altitude(altitude_m))

    def weights_at(self, d_north, d_east, edge: float, altitude_m, rpy, speed) -> np.ndarray:
        yaw = np.asarray(rpy, dtype=float)[..., 2]
        d = self._d(altitude_m)
        return self.sensor.weights_at(np.asarray(d_north) + d * np.cos(yaw), np.asarray(d_east) + d * np.sin(yaw),
                                      edge, altitude_m, rpy, speed)

    def reach_at(self, altitude_m, rpy) -> float:
        return float(self.sensor.reach_at(altitude_m, rpy)) + float(np.max(np.abs(self._d(altitude_m))))


def vehicle_path(path, d: float, spacing: float | None = None) -> np.ndarray:
    """The vehicle's path (M, 2) whose footprint, ``d`` m ahead along its heading, traces the
    polyline ``path`` (N, 2) (module docstring), ``path`` resampled every ``spacing`` m
    (default ``d / 8``) first; ``d = 0``: the resampled path itself."""
    f = np.asarray(path, dtype=float)
    if f.ndim != 2 or f.shape[1] != 2 or not np.all(np.isfinite(f)):
        raise ValueError("path must be a finite (N, 2) array")
    if not (math.isfinite(d) and d >= 0):
        raise ValueError(f"look-ahead must be >= 0 m, got {d!r}")
    step = float(spacing) if spacing is not None else max(d / 8.0, 1e-3)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"spacing must be > 0, got {spacing!r}")
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(f, axis=0).T))])
    if len(f) < 2 or s[-1] == 0:
        return f[:1].copy()
    t = np.linspace(0.0, s[-1], int(math.ceil(s[-1] / step)) + 1)
    f = np.stack([np.interp(t, s, f[:, 0]), np.interp(t, s, f[:, 1])], axis=1)
    if d == 0:
        return f
    v = np.empty_like(f)
    u = (f[1] - f[0]) / np.hypot(*(f[1] - f[0]))  # the heading: towards the footprint
    v[0] = f[0] - d * u
    for k in range(1, len(f)):
        df = f[k] - f[k - 1]
        vk = v[k - 1] + max(float(u @ df), 0.0) * u  # the trailer moves along its stick, never back
        g = f[k] - vk
        n = math.hypot(g[0], g[1])
        u = g / n if n > 1e-12 else u
        v[k] = f[k] - d * u
    return v
