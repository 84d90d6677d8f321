"""Regions of the map from the start (issue 18): a mass-balanced partition of the map.

``partition(points, weights, n)`` splits the map's mass into ``n`` regions of about equal
mass (our choice: k-means over the map's grid weighted by its value, seeded at the highest
point then the farthest weighted ones, with additive power-diagram weights ``b_j`` nudged
toward equal mass; a region is ``{x : j = argmax_k (b_k - |x - c_k|^2)}``, ``labels``).
``assign`` gives each member the region nearest its position (least total distance,
``scipy.optimize.linear_sum_assignment``). Every member computes the same regions from the
same map and the same members' positions. Pure: numpy in/out.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["assign", "labels", "map_grid", "partition"]


def map_grid(umap, n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """An ``n`` x ``n`` grid (m, 2) over ``umap.bounds`` and the map's values (m,) there."""
    b = umap.bounds
    g = np.stack(np.meshgrid(np.linspace(b[0], b[1], n), np.linspace(b[2], b[3], n), indexing="ij"), -1)
    pts = g.reshape(-1, 2)
    return pts, np.clip(np.asarray(umap.value(pts), dtype=float), 0.0, None)


def partition(points, weights, n: int, iters: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """(centres (n, 2), biases (n,)) of ``n`` regions of about equal mass (module docstring)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    h = np.asarray(weights, dtype=float).reshape(-1)
    c = [p[int(np.argmax(h))]]
    while len(c) < n:
        d2 = np.min(np.sum((p[:, None, :] - np.asarray(c)[None]) ** 2, -1), axis=1)
        c.append(p[int(np.argmax(h * d2))])
    c = np.asarray(c, dtype=float)
    b = np.zeros(n)
    extent = float(np.ptp(p[:, 0]) * np.ptp(p[:, 1])) / max(n, 1)
    target = h.sum() / n
    for _ in range(iters):
        label = labels(p, c, b)
        mass = np.bincount(label, weights=h, minlength=n)
        for j in range(n):
            if mass[j] > 0:
                c[j] = (h[label == j, None] * p[label == j]).sum(0) / mass[j]
        if target > 0:
            b += 0.25 * extent * (target - mass) / target
            b -= b.mean()
    return c, b


def labels(points, centres, biases) -> np.ndarray:
    """The region index (...,) of each of ``points`` (..., 2): ``argmax_k (b_k - |x - c_k|^2)``."""
    x = np.asarray(points, dtype=float)
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    return np.argmax(np.asarray(biases, dtype=float) - np.sum((x[..., None, :] - c) ** 2, axis=-1), axis=-1)


def assign(centres, positions) -> np.ndarray:
    """Region index per member (len(positions),): the assignment of least total distance."""
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    x = np.asarray(positions, dtype=float).reshape(-1, 2)
    rows, cols = linear_sum_assignment(np.hypot(x[:, None, 0] - c[None, :, 0], x[:, None, 1] - c[None, :, 1]))
    out = np.zeros(len(x), dtype=int)
    out[rows] = cols
    return out
