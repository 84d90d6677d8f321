"""Where the uncertainty is: a map's local maxima and coarse candidate points.

Used by the coverage mode to pick the next region once the optimizer has nothing left to
climb nearby (our choice, issue 4; the thesis's single-map tests leave it open), and by the
plan figure to mark the local maxima. Computed once per map, never per waypoint.
"""

from __future__ import annotations

import numpy as np

from companion.maps import GaussianMixture, GridMap
from companion.planner.hybrid import maximize

__all__ = ["local_maxima", "candidate_points", "Candidates"]


def _clip(umap, pts: np.ndarray) -> np.ndarray:
    b = umap.bounds
    return np.stack([np.clip(pts[:, 0], b[0], b[1]), np.clip(pts[:, 1], b[2], b[3])], axis=1)


def _dedupe(pts: np.ndarray, vals: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(-vals, kind="stable")
    keep: list[int] = []
    for i in order:
        if all(np.hypot(*(pts[i] - pts[j])) > radius for j in keep):
            keep.append(int(i))
    return pts[keep], vals[keep]


def local_maxima(umap, max_points: int = 64, max_components: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima of ``umap`` inside its bounds, highest first: ``(points (n, 2), values (n,))``.

    A mixture (up to ``max_components``): climb from every mean (trust-region Newton) and merge
    results closer than 0.1 m. A raster: its strict interior peaks (4-neighbourhood). Other
    maps: the peaks of a 64x64 sampling of the bounds.
    """
    if isinstance(umap, GaussianMixture) and len(umap) <= max_components:
        found = []
        for mu in umap.means:
            res = maximize(umap, _clip(umap, mu[None])[0], "A+TRN", tol=1e-6, max_iter=200)
            found.append(res.x)
        pts = _clip(umap, np.array(found))
        vals = np.asarray(umap.value(pts), dtype=float)
        pts, vals = _dedupe(pts, vals, 0.1)
        return pts[:max_points], vals[:max_points]
    if isinstance(umap, GridMap):
        v = umap.values
        north, east = umap.cell_centers()
    else:
        b = umap.bounds
        north, east = np.linspace(b[0], b[1], 64), np.linspace(b[2], b[3], 64)
        nn, ee = np.meshgrid(north, east, indexing="ij")
        v = np.asarray(umap.value(np.stack([nn, ee], -1)), dtype=float)
    c = v[1:-1, 1:-1]
    peak = (c > v[:-2, 1:-1]) & (c >= v[2:, 1:-1]) & (c > v[1:-1, :-2]) & (c >= v[1:-1, 2:]) & (c > 0)
    i, j = np.nonzero(peak)
    vals = c[i, j]
    order = np.argsort(-vals, kind="stable")[:max_points]
    pts = np.stack([north[i[order] + 1], east[j[order] + 1]], axis=1)
    return pts, vals[order]


def candidate_points(umap, samples: int = 48, keep: int | None = None) -> np.ndarray:
    """Local maxima plus the ``keep`` (default: all) highest points with positive value of a
    ``samples``x``samples`` sampling of the bounds: the places the coverage mode may head for
    next, shape (n, 2)."""
    peaks, _ = local_maxima(umap)
    b = umap.bounds
    north = np.linspace(b[0], b[1], samples)
    east = np.linspace(b[2], b[3], samples)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    grid = np.stack([nn.ravel(), ee.ravel()], axis=1)
    vals = np.asarray(umap.value(grid), dtype=float)
    order = np.argsort(-vals, kind="stable")[:keep]
    top = grid[order][vals[order] > 0]
    return np.concatenate([peaks.reshape(-1, 2), top], axis=0)


class Candidates:
    """The coverage mode's places to head for on one map (computed on first use, once).

    ``best(residual, coverage, here, dr)`` picks, among the points not yet ``consume``d that are
    mostly uncovered (``c < 1/2``) and have residual above 1e-3 of the highest point's value,
    the one with the best ``residual / (distance + dr)``; it returns ``(index, point, residual,
    highest residual)`` or None when nothing is left.
    """

    def __init__(self, umap):
        self.map = umap
        self.points: np.ndarray | None = None
        self.alive = np.zeros(0, dtype=bool)
        self.h_ref = 0.0

    def _ensure(self) -> np.ndarray:
        if self.points is None:
            self.points = candidate_points(self.map)
            self.alive = np.ones(self.points.shape[0], dtype=bool)
            self.h_ref = float(np.max(self.map.value(self.points), initial=0.0))
        return self.points

    def best(self, residual, coverage, here, dr: float):
        pts = self._ensure()
        if not np.any(self.alive):
            return None
        vals = np.asarray(residual.value(pts), dtype=float)
        cov = np.asarray(coverage.evaluate(pts), dtype=float)
        ok = self.alive & (cov < 0.5) & (vals > 1e-3 * self.h_ref)
        if not np.any(ok):
            return None
        dist = np.hypot(*(pts - np.asarray(here, dtype=float)).T)
        score = np.where(ok, vals / (dist + dr), -np.inf)
        i = int(np.argmax(score))
        return i, pts[i].copy(), float(vals[i]), float(vals[ok].max())

    def consume(self, i: int) -> None:
        self.alive[i] = False
