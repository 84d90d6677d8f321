"""Weights of a convex ground polygon (a camera's quadrilateral), vectorized over poses.

Pure numerics: offsets (north, east) m from the ground point below the sensor, polygons
(..., K, 2) broadcasting with them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["counter_clockwise", "signed_inside", "shoelace_area", "rotate_ne"]


def shoelace_area(poly) -> np.ndarray:
    """Signed area of polygon(s) (..., K, 2) in the (north, east) plane (> 0: counter-clockwise
    with north as x and east as y)."""
    p = np.asarray(poly, dtype=float)
    x, y = p[..., 0], p[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def counter_clockwise(poly) -> np.ndarray:
    """The polygon(s) with their vertices reordered counter-clockwise where needed."""
    p = np.asarray(poly, dtype=float)
    flip = shoelace_area(p) < 0
    return np.where(flip[..., None, None], p[..., ::-1, :], p)


def signed_inside(d_north, d_east, poly) -> np.ndarray:
    """Smallest signed distance (m) of the points to the edges of the convex counter-clockwise
    polygon(s) ``poly`` (..., K, 2): > 0 inside, < 0 outside (a lower bound of the distance)."""
    p = np.asarray(poly, dtype=float)
    a = p
    b = np.roll(p, -1, axis=-2)
    e = b - a
    length = np.maximum(np.hypot(e[..., 0], e[..., 1]), 1e-12)
    dn = np.asarray(d_north, dtype=float)[..., None]
    de = np.asarray(d_east, dtype=float)[..., None]
    cross = e[..., 0] * (de - a[..., 1]) - e[..., 1] * (dn - a[..., 0])
    return np.min(cross / length, axis=-1)


def rotate_ne(points, yaw) -> np.ndarray:
    """Rotate (north, east) points (..., 2) by ``yaw`` (rad, clockwise seen from above, as NED
    yaw is); ``yaw`` broadcasts with the points' leading axes ``...``."""
    p = np.asarray(points, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    n = c * p[..., 0] - s * p[..., 1]
    e = s * p[..., 0] + c * p[..., 1]
    return np.stack([n, e], axis=-1)
