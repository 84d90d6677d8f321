"""Separation between members (issue 18): altitude layers, planned-path deconfliction, and the
measured-separation monitor the flight envelope reads. Pure functions and a small protocol.

Two barriers (our choice): each member flies its own altitude layer (``altitude_for``); the
planned path keeps ``min_separation_m`` horizontally from the last known positions and
announced next waypoints of the members that fly within ``vertical_separation_m`` of its
altitude (``deconflict`` moves a waypoint that would come closer out to the minimum, radially
away from the conflict). With the default layers (2 m apart, vertical minimum 1 m) no two
members share a layer, so the second barrier acts only when layers are configured closer than
the vertical minimum (``altitude_layer_m`` 0 flies every member at one altitude): deconflicting
members in other layers cost the fleet 10-20 % of its speed in the bench for no safety. A *measured* 3-D separation below
the minimum is a failsafe: the envelope asks a ``SeparationSource`` (``FleetNode``) every tick;
separation is lost (as in air traffic control) when another member is both within
``min_separation_m`` horizontally and within ``vertical_separation_m`` vertically.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

__all__ = ["SeparationSource", "altitude_for", "deconflict", "min_distance"]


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


def min_distance(a, b) -> float:
    """Horizontal distance between two positions (north, east[, down])."""
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))
