"""Altitude as a decision (issue 15): the survey altitude with the most expected detection per
metre flown. Pure numerics.

Flying level and straight at altitude ``h`` a ground point at cross-track offset ``y`` is
detected with the best probability any look of that pass gives it, ``P(y) = max_x w_h(x, y)``
(the looks of one pass are not independent: ``companion.sensor.looks``); the expected
detection per metre flown is the effective sweep width ``W(h) = integral P(y) dy`` (m: a disc
of radius r gives 2 r). Higher sees wider but worse.
"""

from __future__ import annotations

import math

import numpy as np

from companion.sensor.pose import PoseSensor

__all__ = ["effective_width", "best_altitude", "altitude_for_budget", "predicted_detection", "AltitudeTable"]

PLAN_EFFICIENCY = 0.7  # share of the swept area a planner lays on the densest ground (bench fit)


def effective_width(footprint, samples: int = 241) -> float:
    """``W`` (m) of a footprint flown north (its weights at yaw 0), on a grid of ``samples``^2
    points over its reach."""
    r = float(footprint.reach)
    x = np.linspace(-r, r, samples)
    step = x[1] - x[0]
    w = footprint.weights(x[:, None], x[None, :], step)
    return float(np.max(w, axis=0).sum() * step)


def best_altitude(sensor, limits, speed: float = 0.0, candidates: int = 81) -> float:
    """The altitude in ``limits = (low, high)`` (m) maximizing ``W(h)`` at ``speed`` (ties and
    pose-independent sensors: the lowest); a coarse grid of ``candidates`` then a golden-section
    refinement around the best node."""
    lo, hi = (float(v) for v in limits)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
        raise ValueError(f"altitude limits must be 0 < low <= high, got {limits!r}")
    if not isinstance(sensor, PoseSensor) or lo == hi:
        return lo

    def W(h: float) -> float:
        return effective_width(sensor.at(h, (0.0, 0.0, 0.0), speed))

    hs = np.linspace(lo, hi, candidates)
    ws = np.array([W(h) for h in hs])
    k = int(np.argmax(ws))
    if ws[k] <= 0:
        return lo
    a, b = hs[max(k - 1, 0)], hs[min(k + 1, candidates - 1)]
    g = (math.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = W(c), W(d)
    for _ in range(20):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = W(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = W(d)
    best = 0.5 * (a + b)
    return float(best) if W(best) >= ws[k] else float(hs[k])


def _densest_share(cell_mass) -> np.ndarray:
    """Cumulative mass share of the cells, heaviest first, with a leading 0."""
    m = np.sort(np.asarray(cell_mass, dtype=float).reshape(-1))[::-1]
    total = float(m.sum())
    if not (math.isfinite(total) and total > 0):
        raise ValueError("the map has no mass to detect")
    return np.concatenate([[0.0], np.cumsum(m) / total])


def _predicted(sensor, share, cell_area, length_m, altitude_m, speed, efficiency) -> float:
    view = sensor.at(altitude_m, (0.0, 0.0, 0.0), speed) if isinstance(sensor, PoseSensor) else sensor
    swath = float(view.swath)
    if swath <= 0:
        return 0.0
    cells = (efficiency * swath * max(float(length_m), 0.0) + float(view.area)) / float(cell_area)
    n = share.size - 1
    k = int(min(math.floor(cells), n))
    covered = share[k] + ((share[k + 1] - share[k]) * (cells - k) if k < n else 0.0)
    return effective_width(view) / swath * min(1.0, float(covered))


def predicted_detection(sensor, cell_mass, cell_area: float, length_m: float, altitude_m: float,
                        speed: float = 0.0, efficiency: float = PLAN_EFFICIENCY) -> float:
    """Predicted expected detected mass fraction of a ``length_m`` path flown at ``altitude_m``:
    the mean detection across the swath ``W(h) / swath(h)`` times the mass share of the
    densest ground of area ``efficiency * swath(h) * length + area(h)`` (the score's upper
    bound with the planner's share; ``cell_mass`` the map's mass per raster cell of
    ``cell_area`` m^2)."""
    return _predicted(sensor, _densest_share(cell_mass), cell_area, length_m, altitude_m, speed, efficiency)


class AltitudeTable:
    """``altitude_for_budget``'s candidates with what depends on the altitude alone computed
    once (``W(h) / swath(h)``, ``swath(h)``, ``area(h)``), for many maps and budgets (the
    per-peak altitudes: ``companion.planner.altitude_plan``)."""

    def __init__(self, sensor, limits, speed: float = 0.0, candidates: int = 46):
        lo, hi = (float(v) for v in limits)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ValueError(f"altitude limits must be 0 < low <= high, got {limits!r}")
        self.fixed = lo if not isinstance(sensor, PoseSensor) or lo == hi else None
        self.altitudes = np.linspace(lo, hi, candidates)
        views = [] if self.fixed is not None else [sensor.at(h, (0.0, 0.0, 0.0), speed) for h in self.altitudes]
        self.swath = np.array([float(v.swath) for v in views])
        self.area = np.array([float(v.area) for v in views])
        self.mean = np.array([effective_width(v) / float(v.swath) if v.swath > 0 else 0.0 for v in views])

    def best(self, cell_mass, cell_area: float, length_m: float, efficiency: float = PLAN_EFFICIENCY) -> float:
        """The candidate maximizing ``predicted_detection`` (the first of ties: the lowest)."""
        if self.fixed is not None:
            return self.fixed
        share = _densest_share(cell_mass)
        n = share.size - 1
        cells = (efficiency * self.swath * max(float(length_m), 0.0) + self.area) / float(cell_area)
        k = np.minimum(np.floor(cells).astype(np.intp), n)
        nxt = share[np.minimum(k + 1, n)] - share[k]
        covered = share[k] + np.where(k < n, nxt * (cells - k), 0.0)
        scores = np.where(self.swath > 0, self.mean * np.minimum(1.0, covered), 0.0)
        return float(self.altitudes[int(np.argmax(scores))])


def altitude_for_budget(sensor, cell_mass, cell_area: float, length_m: float, limits, speed: float = 0.0,
                        candidates: int = 46) -> float:
    """Issue 15, altitude as a decision for a map and a path budget: the altitude in
    ``limits`` maximizing ``predicted_detection`` (higher sees wider but worse; a short path
    on a peaked map fills the densest ground either way, a long one saturates it and wants the
    best look). A pose-independent sensor: the lowest altitude."""
    return AltitudeTable(sensor, limits, speed, candidates).best(cell_mass, cell_area, length_m)
