"""Where the uncertainty is: a map's local maxima and coarse candidate points.

Used by the coverage mode to pick the next region once the optimizer has nothing left to
climb nearby (our choice, issue 4; the thesis's single-map tests leave it open), and by the
plan figure to mark the local maxima. Computed once per map, never per waypoint, and
incrementally (``Candidates.prepare``): a mixture's climbs advance a few optimizer iterations at
a time, so no single call of the waypoint generator pays the whole search (issue 12).
"""

from __future__ import annotations

import numpy as np

from companion.maps import GaussianMixture, GridMap
from companion.planner.hybrid import HybridOptimizer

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


class _Climbs:
    """``maximize(umap, mean, "A+TRN", tol=1e-6, max_iter=200)`` from every mean in turn,
    resumable: ``advance(n)`` takes at most ``n`` iterations in all."""

    TOL, MAX_ITER = 1e-6, 200

    def __init__(self, umap: GaussianMixture):
        self.map = umap
        self.starts = _clip(umap, np.asarray(umap.means, dtype=float))
        self.found: list[np.ndarray] = []
        self._opt: HybridOptimizer | None = None

    @property
    def done(self) -> bool:
        return len(self.found) == len(self.starts)

    def advance(self, n: int) -> None:
        while n > 0 and not self.done:
            if self._opt is None:
                self._opt = HybridOptimizer(self.map, "A+TRN", dx=0.1)
                self._opt.reset(self.starts[len(self.found)])
            opt = self._opt
            finished = False
            while n > 0:
                prev = opt.x
                x, _ = opt.step()
                n -= 1
                if np.hypot(*(x - prev)) <= self.TOL or opt.iteration >= self.MAX_ITER:
                    finished = True
                    break
            if finished:
                self.found.append(opt.x.copy())
                self._opt = None

    def maxima(self, max_points: int) -> tuple[np.ndarray, np.ndarray]:
        self.advance(1 << 62)
        pts = _clip(self.map, np.array(self.found))
        vals = np.asarray(self.map.value(pts), dtype=float)
        pts, vals = _dedupe(pts, vals, 0.1)
        return pts[:max_points], vals[:max_points]


def _climbable(umap, max_components: int) -> bool:
    return isinstance(umap, GaussianMixture) and len(umap) <= max_components


def local_maxima(umap, max_points: int = 64, max_components: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima of ``umap`` inside its bounds, highest first: ``(points (n, 2), values (n,))``.

    A mixture (up to ``max_components``): climb from every mean (trust-region Newton) and merge
    results closer than 0.1 m. A raster: its strict interior peaks (4-neighbourhood). Other
    maps: the peaks of a 64x64 sampling of the bounds.
    """
    if _climbable(umap, max_components):
        return _Climbs(umap).maxima(max_points)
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


def _sample_top(umap, samples: int, keep: int | None) -> np.ndarray:
    b = umap.bounds
    north = np.linspace(b[0], b[1], samples)
    east = np.linspace(b[2], b[3], samples)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    grid = np.stack([nn.ravel(), ee.ravel()], axis=1)
    vals = np.asarray(umap.value(grid), dtype=float)
    order = np.argsort(-vals, kind="stable")[:keep]
    return grid[order][vals[order] > 0]


def candidate_points(umap, samples: int = 48, keep: int | None = None) -> np.ndarray:
    """Local maxima plus the ``keep`` (default: all) highest points with positive value of a
    ``samples``x``samples`` sampling of the bounds: the places the coverage mode may head for
    next, shape (n, 2)."""
    peaks, _ = local_maxima(umap)
    return np.concatenate([peaks.reshape(-1, 2), _sample_top(umap, samples, keep)], axis=0)


class Candidates:
    """The coverage mode's places to head for on one map (``candidate_points``, computed once).

    ``prepare(n)`` advances the search by at most ``n`` optimizer iterations (a mixture's climbs;
    other maps are searched in one go at first use). ``best(residual, coverage, here, dr)``
    picks, among the points not yet ``consume``d that are mostly uncovered (``c < 1/2``) and have
    residual above 1e-3 of the highest point's value, the one with the best ``residual /
    (distance + dr)``; it returns ``(index, point, residual, highest residual)`` or None when
    nothing is left. Points whose map value is at most that floor can never qualify (the
    residual is at most the map) and are left out once the points are known.
    """

    def __init__(self, umap):
        self.map = umap
        self.points: np.ndarray | None = None
        self.alive = np.zeros(0, dtype=bool)
        self.h_ref = 0.0
        self._climbs = _Climbs(umap) if _climbable(umap, 200) else None
        self._memo = None

    def prepare(self, n: int) -> None:
        if self.points is None and self._climbs is not None:
            self._climbs.advance(n)

    def _ensure(self) -> np.ndarray:
        if self.points is None:
            if self._climbs is not None:
                peaks = self._climbs.maxima(64)[0]
                pts = np.concatenate([peaks.reshape(-1, 2), _sample_top(self.map, 48, None)], axis=0)
            else:
                pts = candidate_points(self.map)
            base = np.asarray(self.map.value(pts), dtype=float)
            self.h_ref = float(np.max(base, initial=0.0))
            self.points = pts[base > 1e-3 * self.h_ref]
            self.alive = np.ones(self.points.shape[0], dtype=bool)
        return self.points

    def best(self, residual, coverage, here, dr: float):
        pts = self._ensure()
        key = (id(coverage), coverage.segments_committed, coverage.pending, float(here[0]), float(here[1]), dr)
        if self._memo is not None and self._memo[0] == key and self._memo[1] == int(self.alive.sum()):
            return self._memo[2]
        out = self._best(residual, coverage, here, dr, pts)
        self._memo = (key, int(self.alive.sum()), out)
        return out

    def _best(self, residual, coverage, here, dr: float, pts: np.ndarray):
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
        self._memo = None
