"""Separation between members (issue 18): altitude layers, planned-path deconfliction, and the
measured-separation monitor the flight envelope reads. Pure functions and a small protocol.

Two barriers (our choice): the planned path keeps ``min_separation_m`` (plus a buffer for the
others' motion between their messages) horizontally from the last known positions and
announced next waypoints of *every* live member (``deconflict_step`` turns a waypoint whose leg
would come closer around the conflict, along the circle of the clearance), and each member also
flies its own altitude layer (``altitude_for``), so a residual horizontal conflict is still
vertically separated. A *measured* separation below the minimum is a failsafe: the envelope
asks a ``SeparationSource`` (``FleetNode``) every tick; separation is lost (as in air traffic
control) when another member is both within ``min_separation_m`` horizontally and within
``vertical_separation_m`` vertically (the layers make that a double failure).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

__all__ = ["SeparationSource", "altitude_for", "deconflict", "deconflict_step", "min_distance", "segment_distances",
           "segment_segment_distances"]


class SeparationSource(Protocol):
    """The nearest other member, for the envelope's separation limit."""

    min_separation_m: float
    vertical_separation_m: float

    def nearest(self, position_ned) -> tuple[float, float, int] | None:
        """(horizontal m, vertical m, vehicle id) of the live member horizontally nearest to
        ``position_ned``, or None."""


def altitude_for(vehicle_id: int, base_altitude_m: float, layer_m: float) -> float:
    """Vehicle ``vehicle_id``'s survey altitude: its layer above ``base_altitude_m``."""
    return float(base_altitude_m) + max(int(vehicle_id) - 1, 0) * float(layer_m)


def deconflict(xy, others, min_sep: float, bounds=None) -> np.ndarray:
    """``xy`` (2,) moved out to ``min_sep`` from every point of ``others`` (m, 2) it is closer
    to (radially away, a few passes), clipped to ``bounds``; ``xy`` itself if none is close."""
    p = np.asarray(xy, dtype=float).reshape(2).copy()
    pts = np.asarray(others, dtype=float).reshape(-1, 2)
    if min_sep <= 0 or len(pts) == 0:
        return p
    for _ in range(4):
        d = np.hypot(*(pts - p).T)
        close = d < min_sep
        if not np.any(close):
            break
        k = int(np.argmin(np.where(close, d, np.inf)))
        away = p - pts[k]
        n = math.hypot(*away)
        away = away / n if n > 1e-9 else np.array([1.0, 0.0])
        p = pts[k] + away * (min_sep * 1.05)
        if bounds is not None:
            b = bounds
            p = np.array([min(max(p[0], b[0]), b[1]), min(max(p[1], b[2]), b[3])])
    return p


def segment_distances(a, b, points) -> np.ndarray:
    """Distances (m,) of ``points`` (m, 2) to the segment from ``a`` to ``b`` (2,)."""
    a = np.asarray(a, dtype=float).reshape(2)
    ab = np.asarray(b, dtype=float).reshape(2) - a
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    L2 = float(ab @ ab)
    t = np.clip(((pts - a) @ ab) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(pts))
    return np.hypot(*(pts - (a + t[:, None] * ab)).T)


def segment_segment_distances(a, b, segments) -> np.ndarray:
    """Distances (m,) from the segment ``a``-``b`` (2,) to each of ``segments`` (m, 2, 2): 0 where
    they cross, else the least of the four end-to-segment distances."""
    a = np.asarray(a, dtype=float).reshape(2)
    b = np.asarray(b, dtype=float).reshape(2)
    s = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    if len(s) == 0:
        return np.zeros(0)
    p, q = s[:, 0], s[:, 1]
    d = np.minimum(segment_distances(a, b, p), segment_distances(a, b, q))
    for k in range(len(s)):
        d[k] = min(d[k], float(segment_distances(p[k], q[k], np.stack([a, b])).min()))

    def cross(o, u, w):
        return (u[..., 0] - o[..., 0]) * (w[..., 1] - o[..., 1]) - (u[..., 1] - o[..., 1]) * (w[..., 0] - o[..., 0])

    hit = (cross(a, b, p) * cross(a, b, q) < 0) & (cross(p, q, a) * cross(p, q, b) < 0)
    return np.where(hit, 0.0, d)


def deconflict_step(prev, xy, others, clearance: float, bounds=None, max_leg_m: float = 0.75,
                    paths=None) -> np.ndarray:
    """The next waypoint from ``prev`` toward ``xy`` (2,) whose leg keeps ``clearance`` from every
    point of ``others`` (m, 2) (our choice, issue 18: heading sampling): ``xy`` itself if its
    leg is clear; else a leg of the same length (0.2 to ``max_leg_m``) turned from the heading to
    ``xy`` by the least of 15, -15, 30, ... 180 degrees (the same side first on every member:
    two members meeting head on both turn the same way and pass) that keeps ``clearance`` from
    every point and, from one already nearer, comes no closer on the leg and ends farther by
    half the leg (it backs out); if none does, it holds where it is if that is clear, else takes
    the leg that breaks it least. Clipped to
    ``bounds``. ``paths`` (k, 2, 2): the others' committed paths as segments; the leg keeps
    ``clearance`` from them too (from one already nearer: no closer)."""
    a = np.asarray(prev, dtype=float).reshape(2)
    p = np.asarray(xy, dtype=float).reshape(2).copy()
    pts = np.asarray(others, dtype=float).reshape(-1, 2)
    segs = np.zeros((0, 2, 2)) if paths is None else np.asarray(paths, dtype=float).reshape(-1, 2, 2)
    if clearance <= 0 or (len(pts) == 0 and len(segs) == 0):
        return p
    d_a = np.hypot(*(pts - a).T)
    need = np.minimum(clearance, d_a) - 1e-9
    need_s = np.minimum(clearance, segment_segment_distances(a, a, segs)) - 1e-9

    def seg_score(c) -> float:
        return float(np.min(segment_segment_distances(a, c, segs) - need_s)) if len(segs) else math.inf

    if (np.all(segment_distances(a, p, pts) >= need) and np.all(d_a >= clearance)
            and seg_score(p) >= 0.0 and np.all(need_s >= clearance - 1e-9)):
        return p
    if len(pts) == 0:
        pts = segs[:, 0]
        d_a = np.hypot(*(pts - a).T)
        need = np.full(len(pts), -math.inf)
    v = p - a
    L = math.hypot(*v)
    if L > 1e-9:
        th0 = math.atan2(v[1], v[0])
    else:  # no move asked for: step away from the nearest
        o = pts[int(np.argmin(np.hypot(*(pts - a).T)))]
        th0 = math.atan2(a[1] - o[1], a[0] - o[0])
    L = min(max(L, 0.2), max_leg_m)
    best, best_score = a.copy(), -math.inf
    for k in range(25):
        dth = math.radians(15.0 * ((k + 1) // 2) * (1 if k % 2 else -1)) if k else 0.0
        c = a + L * np.array([math.cos(th0 + dth), math.sin(th0 + dth)])
        if bounds is not None:
            b = bounds
            c = np.array([min(max(c[0], b[0]), b[1]), min(max(c[1], b[2]), b[3])])
        end = np.hypot(*(pts - c).T)
        score = min(float(np.min(segment_distances(a, c, pts) - need)),
                    float(np.min(end - np.minimum(clearance, d_a + 0.5 * L))) + 1e-9 if np.all(np.isfinite(need))
                    else math.inf, seg_score(c))
        if score >= 0.0:
            return c
        if score > best_score:
            best, best_score = c, score
    if np.all(d_a >= clearance) and seg_score(a) >= 0.0:
        return a.copy()  # clear where it is and no heading keeps it clear: it holds (the others move on)
    return best


def min_distance(a, b) -> float:
    """Horizontal distance between two positions (north, east[, down])."""
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))
