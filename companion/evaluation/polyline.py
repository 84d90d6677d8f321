"""Polylines of a path (north, east) m, optionally with the altitude flown as a third column
(north, east, altitude m above the ground; issue 15, altitude per peak): lengths and arc length
are horizontal (the budget is ground flown), every column is interpolated. Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["polyline_length", "resample_polyline", "densify_polyline", "truncate_polyline", "path_headings",
           "split_altitude"]


def _as_path(xy) -> np.ndarray:
    pts = np.asarray(xy, dtype=float)
    if pts.ndim == 1 and pts.shape == (2,):
        pts = pts[None, :]
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"a path must be an (N, 2) array of (north, east) metres, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("a path contains NaN or infinite positions")
    return pts


def _as_polyline(xy) -> np.ndarray:
    """An (N, 2) path, or (N, 3) with the altitude (m, > 0) as the third column."""
    pts = np.asarray(xy, dtype=float)
    if pts.ndim == 2 and pts.shape[1] == 3:
        if not np.all(np.isfinite(pts)):
            raise ValueError("a path contains NaN or infinite positions")
        if np.any(pts[:, 2] <= 0):
            raise ValueError("a path's altitudes (third column, m above the ground) must be positive")
        return pts
    return _as_path(pts)


def split_altitude(path) -> tuple[np.ndarray, np.ndarray | None]:
    """``(xy (N, 2), altitude (N,) or None)`` of an (N, 2) or (N, 3) path."""
    pts = _as_polyline(path)
    return (pts[:, :2], pts[:, 2].copy()) if pts.shape[1] == 3 else (pts, None)


def _arc_lengths(pts: np.ndarray) -> np.ndarray:
    """Cumulative horizontal length (m) at each vertex of a polyline, starting at 0."""
    if len(pts) < 2:
        return np.zeros(len(pts))
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts[:, :2], axis=0).T))])


def polyline_length(xy) -> float:
    """Length in metres of the polyline through the (N, 2) positions ``xy``."""
    pts = _as_polyline(xy)
    return float(_arc_lengths(pts)[-1]) if len(pts) else 0.0


def resample_polyline(xy, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing`` metres (or closer) along a polyline, ends included.

    Returns ``(points (M, 2) (or (M, 3) with the altitude), arc_length (M,))``; the samples
    are equally spaced in (horizontal) arc length, so consecutive samples are at most
    ``spacing`` apart.
    """
    if not spacing > 0:
        raise ValueError(f"spacing must be positive, got {spacing}")
    pts = _as_polyline(xy)
    s = _arc_lengths(pts)
    if len(pts) == 0:
        return pts.copy(), s
    keep = np.concatenate([[True], np.diff(s) > 0])  # drop repeated vertices
    pts, s = pts[keep], s[keep]
    total = s[-1]
    if total == 0:
        return pts[:1].copy(), np.zeros(1)
    n = int(math.ceil(total / spacing - 1e-9))
    t = np.linspace(0.0, total, n + 1)
    out = np.stack([np.interp(t, s, pts[:, k]) for k in range(pts.shape[1])], axis=1)
    return out, t


def densify_polyline(xy, spacing: float) -> np.ndarray:
    """The polyline's vertices with points inserted so that no two consecutive ones are more
    than ``spacing`` metres apart; same shape and length as the polyline, corners kept."""
    if not spacing > 0:
        raise ValueError(f"spacing must be positive, got {spacing}")
    pts = _as_polyline(xy)
    if len(pts) < 2:
        return pts.copy()
    seg = np.diff(pts, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(*seg[:, :2].T) / spacing - 1e-9).astype(np.intp))
    owner = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(owner.size) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([pts[owner] + seg[owner] * frac[:, None], pts[-1:]])


def truncate_polyline(xy, length: float) -> np.ndarray:
    """The first ``length`` metres of a polyline (its vertices, with an interpolated end)."""
    pts = _as_polyline(xy)
    s = _arc_lengths(pts)
    if len(pts) < 2 or length >= s[-1]:
        return pts.copy()
    length = max(0.0, float(length))
    k = int(np.searchsorted(s, length, side="right"))  # s[k-1] <= length < s[k]
    seg = s[k] - s[k - 1]
    end = pts[k - 1] + (pts[k] - pts[k - 1]) * ((length - s[k - 1]) / seg)
    return np.vstack([pts[:k], end[None, :]])


def path_headings(pts) -> np.ndarray:
    """NED yaw (rad) along a sampled polyline (M, 2) (or (M, 3)): of the step to the next
    sample (the last keeps the previous one's; a single point: 0)."""
    p = _as_polyline(pts)[:, :2]
    if len(p) < 2:
        return np.zeros(len(p))
    d = np.diff(p, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    return np.concatenate([yaw, yaw[-1:]])
