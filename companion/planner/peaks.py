"""Where the uncertainty is: a map's local maxima and coarse candidate points.

Used by the coverage mode to pick the next region once the optimizer has nothing left to
climb nearby (our choice, issue 4; the thesis's single-map tests leave it open), and by the
plan figure to mark the local maxima. Computed once per map, never per waypoint; a
mixture's climbs run all at once, vectorized (issue 12: a replan's one-off work is cheap).
"""

from __future__ import annotations

import numpy as np

from companion.maps import GaussianMixture, GridMap

__all__ = ["local_maxima", "candidate_points", "Candidates", "REFERENCE_EXTENT_M", "length_scale"]

#: The map extent the peak search's metre lengths are tuned for (the thesis's 30 m arena maps).
REFERENCE_EXTENT_M = 30.0


def length_scale(umap) -> float:
    """Issue 19: the peak search's lengths (trust radius 0.5 m, at most 8 m, merge distance
    0.1 m) times the map's larger side over ``REFERENCE_EXTENT_M``, never below 1 (arena maps
    keep the metre values). The candidate grid is ``samples`` points a side: it scales already."""
    b = umap.bounds
    return max(1.0, max(float(b[1] - b[0]), float(b[3] - b[2])) / REFERENCE_EXTENT_M)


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


def climb_all(umap, starts: np.ndarray, tol: float = 1e-6, max_iter: int = 200, radius0: float = 0.5,
              radius_max: float = 8.0) -> np.ndarray:
    """Trust-region Newton ascent (``methods.newton``'s rule) from every start at once, on a
    map with vectorized ``value``/``gradient``/``hessian``: per point, Newton components where
    the map curves down and radius-long normalized-gradient ones elsewhere, clipped to the trust
    radius, halved until ``h`` increases, radius halved (``rho < 1/4``) or doubled (``rho >
    3/4`` and clipped, at most ``radius_max``). A point stops once its step is at most ``tol``."""
    X = np.array(starts, dtype=float).reshape(-1, 2)
    r = np.full(len(X), float(radius0))
    live = np.ones(len(X), dtype=bool)
    hx = np.full(len(X), np.nan)  # h at X where known (the accepted step's value)
    for _ in range(max_iter):
        idx = np.nonzero(live)[0]
        if idx.size == 0:
            break
        x = X[idx]
        h0 = hx[idx]
        unknown = np.isnan(h0)
        if np.any(unknown):
            h0[unknown] = np.asarray(umap.value(x[unknown]), dtype=float)
        g = np.asarray(umap.gradient(x), dtype=float)
        H = np.asarray(umap.hessian(x), dtype=float)
        lam, vec = np.linalg.eigh(H)
        gv = np.einsum("kji,kj->ki", vec, g)
        gn = np.maximum(np.hypot(g[:, 0], g[:, 1]), 1e-300)
        comp = np.where(lam < 0, -gv / np.where(lam < 0, lam, -1.0), r[idx, None] * gv / gn[:, None])
        p = np.einsum("kij,kj->ki", vec, comp)
        n = np.hypot(p[:, 0], p[:, 1])
        clipped = n > r[idx]
        p = np.where(clipped[:, None], p * (r[idx] / np.maximum(n, 1e-300))[:, None], p)
        todo = np.ones(len(idx), dtype=bool)
        gain = pred = np.zeros(len(idx))
        for _ in range(30):
            pred = np.einsum("ki,ki->k", g, p) + 0.5 * np.einsum("ki,kij,kj->k", p, H, p)
            gain = np.asarray(umap.value(x + p), dtype=float) - h0
            todo = ~((gain > 0) | (pred <= 0))
            if not np.any(todo):
                break
            p = np.where(todo[:, None], 0.5 * p, p)
            clipped &= ~todo
        rho = np.where(pred > 0, gain / np.where(pred > 0, pred, 1.0), 0.0)
        r[idx] = np.where(rho < 0.25, np.maximum(0.5 * r[idx], 1e-6), np.where((rho > 0.75) & clipped, np.minimum(2.0 * r[idx], radius_max), r[idx]))
        flat = (g[:, 0] == 0.0) & (g[:, 1] == 0.0)
        p[flat] = 0.0
        X[idx] = x + p
        hx[idx] = np.where(todo | flat, np.nan, h0 + gain)
        live[idx] = np.hypot(p[:, 0], p[:, 1]) > tol
    return X


def _climbable(umap, max_components: int) -> bool:
    return isinstance(umap, GaussianMixture) and len(umap) <= max_components


def local_maxima(umap, max_points: int = 64, max_components: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Local maxima of ``umap`` inside its bounds, highest first: ``(points (n, 2), values (n,))``.

    A mixture (up to ``max_components``): climb from every mean at once (``climb_all``) and
    merge results closer than 0.1 m (lengths times ``length_scale``). A raster: its strict interior peaks (4-neighbourhood). Other
    maps: the peaks of a 64x64 sampling of the bounds.
    """
    if _climbable(umap, max_components):
        k = length_scale(umap)
        pts = _clip(umap, climb_all(umap, _clip(umap, np.asarray(umap.means, dtype=float)),
                                    tol=1e-6 * k, radius0=0.5 * k, radius_max=8.0 * k))
        vals = np.asarray(umap.value(pts), dtype=float)
        pts, vals = _dedupe(pts, vals, 0.1 * k)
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
    """The coverage mode's places to head for on one map (``candidate_points``, computed once,
    at first use: a few ms on a 15-Gaussian mixture, tens of ms on a 2000x2000 grid).

    ``best(residual, coverage, here, dr)`` picks, among the points not yet ``consume``d that are
    mostly uncovered (``c < 1/2``) and have residual above 1e-3 of the highest point's value,
    the one with the best ``residual / (distance + dr)``; it returns ``(index, point, residual,
    highest residual)`` or None when nothing is left. Points whose map value is at most that
    floor can never qualify (the residual is at most the map) and are left out.
    """

    def __init__(self, umap):
        self.map = umap
        self.points: np.ndarray | None = None
        self.alive = np.zeros(0, dtype=bool)
        self.h_ref = 0.0
        self._memo = None

    def _ensure(self) -> np.ndarray:
        if self.points is None:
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
