"""Altitude per peak (issue 15, "allow altitude changes per peak"): each spiral's altitude
from the sensor model and the ground it surveys, and a climb-rate limited altitude between
peaks. Pure numerics.

At a spiral's centre ``c`` the plan picks ``altitude_for_budget`` (``companion.sensor.altitude``:
mean detection across the swath times the mass share of the densest ground the swept area
holds) over the residual mass of the disc of radius ``R`` around ``c`` and a per-peak path
length ``L`` that does not depend on the altitude: the length a spiral at the configured
altitude ``h0`` needs to cover ``PEAK_RINGS`` of its swaths around the centre,
``L = pi (PEAK_RINGS w0)^2 / w0``; ``R = sqrt(L w_hi / pi) + reach_hi`` is the ground any
candidate altitude could reach with it. A narrow peak is covered within ``L`` from low
(the best look wins); a wide one is not, and a wider swath pays. The altitude flown moves
towards the spiral's by at most ``max_slope`` metres per metre flown horizontally (and at
most ``max_step_m`` per waypoint), so the B-spline follower sees a gentle slope.

``AltitudeField`` is the planner's ``CoverageField`` whose plan segments may carry the
footprint of their altitude (the spiral's rings at ``h`` sweep the swath seen from ``h``).
"""

from __future__ import annotations

import math

import numpy as np

from companion.planner.residual import CoverageField
from companion.sensor import PoseSensor
from companion.sensor.altitude import AltitudeTable
from companion.sensor.looks import LayeredLooks

__all__ = ["AltitudePlan", "AltitudeField", "PEAK_RINGS", "altitude_plan_for"]

PEAK_RINGS = 3.0  # swaths (at the configured altitude) of ground a spiral is budgeted to cover
_SAMPLES = 41  # nodes a side of the neighbourhood's sampling


class AltitudePlan:
    """Per-peak altitudes of ``sensor`` (a ``PoseSensor``) within ``limits = (low, high)`` m,
    the altitude changing by at most ``max_slope`` m per m flown and ``max_step_m`` per
    waypoint; ``speed`` the ground speed the detection model assumes. Starts at the sensor's
    configured altitude (the hand-over's) and moves into the limits at the bounded slope."""

    def __init__(self, sensor, limits, max_slope: float = 0.25, max_step_m: float = 0.5, speed: float = 0.0):
        if not isinstance(sensor, PoseSensor):
            raise ValueError("sensor.altitude_per_peak needs a sensor whose footprint depends on the altitude "
                             "(a camera or a range sensor), not the disc")
        lo, hi = (float(v) for v in limits)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ValueError(f"sensor.min_altitude_m/max_altitude_m: need 0 < low <= high, got {limits!r}")
        if not (max_slope > 0 and max_step_m > 0):
            raise ValueError(f"altitude rate limits must be positive, got slope {max_slope!r}, step {max_step_m!r}")
        self.sensor, self.limits = sensor, (lo, hi)
        self.max_slope, self.max_step_m, self.speed = float(max_slope), float(max_step_m), float(speed)
        self.start_m = float(sensor.altitude_m)  # where the survey starts (the hand-over's altitude)
        w0 = float(sensor.swath)
        self.peak_length_m = math.pi * (PEAK_RINGS * w0) ** 2 / w0
        top = sensor.at_altitude(hi)
        self.radius_m = math.sqrt(self.peak_length_m * float(top.swath) / math.pi) + float(top.reach)
        self._views: dict[float, object] = {}
        self.table = AltitudeTable(sensor, self.limits, self.speed)
        self.current_m = self.target_m = self.start_m  # the altitude flown at the last waypoint, and the aim

    def aim(self, surface, point) -> float:
        """Head for the altitude of a spiral at ``point`` (``for_peak``); returns it."""
        self.target_m = self.for_peak(surface, point)
        return self.target_m

    def advance(self, horizontal_m: float) -> float:
        """The altitude of the next waypoint, ``horizontal_m`` from the last (``step``)."""
        self.current_m = self.step(self.current_m, self.target_m, horizontal_m)
        return self.current_m

    def planned_footprint(self):
        """The footprint at the altitude aimed at (a spiral's rings are its swath apart)."""
        return self.footprint(self.target_m)

    def footprint(self, altitude_m: float):
        """The sensor flown at ``altitude_m`` (cached per altitude)."""
        h = float(altitude_m)
        if h not in self._views:
            if len(self._views) > 256:
                self._views.clear()
            self._views[h] = self.sensor.at_altitude(h)
        return self._views[h]

    def for_peak(self, surface, center) -> float:
        """The altitude of a spiral at ``center`` (north, east) on ``surface`` (the map the
        planner climbs: its residual): ``altitude_for_budget`` over the disc of radius
        ``radius_m`` around it with the path length ``peak_length_m`` (module docstring)."""
        c = np.asarray(center, dtype=float).reshape(2)
        g = np.linspace(-self.radius_m, self.radius_m, _SAMPLES)
        step = float(g[1] - g[0])
        dn, de = np.meshgrid(g, g, indexing="ij")
        inside = np.hypot(dn, de) <= self.radius_m
        vals = np.asarray(surface.value(np.stack([dn + c[0], de + c[1]], axis=-1)), dtype=float)
        mass = np.where(inside & np.isfinite(vals), np.maximum(vals, 0.0), 0.0) * step * step
        if not float(mass.sum()) > 0:
            return self.start_m
        return self.table.best(mass, step * step, self.peak_length_m)

    def step(self, current_m: float, target_m: float, horizontal_m: float) -> float:
        """The altitude after a waypoint ``horizontal_m`` away: ``current_m`` moved towards
        ``target_m`` by at most ``min(max_slope * horizontal_m, max_step_m)``."""
        dz = min(self.max_slope * max(float(horizontal_m), 0.0), self.max_step_m)
        return float(current_m + min(max(float(target_m) - current_m, -dz), dz))


def altitude_plan_for(cfg, sensor, speed: float = 0.0) -> AltitudePlan | None:
    """The ``AltitudePlan`` of a ``SensorConfig`` with ``altitude_per_peak`` (None without):
    ``sensor`` (the model at its survey altitude) within ``min_altitude_m`` .. ``max_altitude_m``
    at most ``altitude_slope`` m per m; ``ValueError`` naming the key for the disc."""
    if not cfg.altitude_per_peak:
        return None
    if not isinstance(sensor, PoseSensor):
        raise ValueError("sensor.altitude_per_peak: the disc sees the same at any altitude; use a camera or a range sensor")
    return AltitudePlan(sensor, (cfg.min_altitude_m, cfg.max_altitude_m), max_slope=cfg.altitude_slope, speed=speed)


class AltitudeField(CoverageField):
    """A ``CoverageField`` whose plan segments may carry their own footprint (``add_segment(p,
    q, footprint)``): the swath seen from the altitude the segment is planned at."""

    def __init__(self, bounds, footprint, cell: float | None = None):
        super().__init__(bounds, footprint, cell)
        self._pending_at: list[tuple[np.ndarray, np.ndarray, object]] = []

    def add_segment(self, p, q, footprint=None) -> None:
        """Queue the segment p-q swept by ``footprint`` (default the field's), in order."""
        fp = self.footprint if footprint is None else footprint
        self._pending_at.append((np.asarray(p, dtype=float).reshape(2), np.asarray(q, dtype=float).reshape(2), fp))

    @property
    def pending(self) -> int:
        return super().pending + len(self._pending_at)

    def commit(self) -> None:
        """The plan's segments in order, each with its footprint, then ``CoverageField.commit``
        (the flown poses)."""
        for p, q, fp in self._pending_at:
            self._mark(p, q, fp, LayeredLooks.PLAN)
        self.segments_committed += len(self._pending_at)
        self._pending_at.clear()
        super().commit()
