"""Uncertainty maps over the horizontal plane (north, east) of the local NED frame, in metres.

Two kinds, one interface (``value``, ``gradient``, ``second_differences``, ``bounds``):

* ``GaussianMixture``: ``h(x) = sum_k w_k N(x; mu_k, Sigma_k)`` (eq. 2.26) with analytic value,
  gradient and Hessian, vectorized over ``(..., 2)`` arrays and chunked so that a large mixture
  over a large grid runs in bounded memory.
* ``GridMap``: a raster (Definition 8) with the central-difference pseudo-gradient (eq. 2.28)
  and bilinear interpolation between the four neighbouring cells (eq. 2.37–2.39) for values,
  pseudo-gradients and second differences. Every query reads only a 4x4 patch around the point,
  so its cost does not depend on the size of the grid.

Loading from files lives in ``companion.map_io`` (re-exported here as ``load_map``).
Bad maps raise ``companion.errors.MapError`` naming the problem.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from companion.errors import MapError

__all__ = [
    "UncertaintyMap",
    "GaussianMixture",
    "GridMap",
    "random_mixture",
    "load_map",
    "MapError",
]

Bounds = tuple[float, float, float, float]  # north_min, north_max, east_min, east_max

# Points x components evaluated at once; bounds the temporaries of a chunked evaluation.
_CHUNK_ELEMENTS = 1 << 20


@runtime_checkable
class UncertaintyMap(Protocol):
    """What the planner needs of a map; positions are (north, east) in metres."""

    bounds: Bounds

    def value(self, xy) -> np.ndarray: ...

    def gradient(self, xy) -> np.ndarray: ...

    def second_differences(self, xy, dx: float | None = None) -> np.ndarray: ...


def _as_points(xy) -> np.ndarray:
    pts = np.asarray(xy, dtype=float)
    if pts.shape[-1:] != (2,):
        raise ValueError(f"points must have a last axis of length 2, got shape {pts.shape}")
    return pts


def _check_bounds(bounds, what: str = "map") -> Bounds:
    try:
        b = tuple(float(v) for v in bounds)
    except (TypeError, ValueError) as exc:
        raise MapError(f"{what}: bounds must be 4 numbers [north_min, north_max, east_min, east_max]") from exc
    if len(b) != 4 or not all(np.isfinite(b)):
        raise MapError(f"{what}: bounds must be 4 finite numbers [north_min, north_max, east_min, east_max]")
    if not (b[0] < b[1] and b[2] < b[3]):
        raise MapError(f"{what}: bounds {list(b)} are empty (need north_min < north_max, east_min < east_max)")
    return b  # type: ignore[return-value]


def _second_differences_dx_sq(h: np.ndarray, dx: float) -> np.ndarray:
    """Turn an (..., 5) array of h at x, x+-dx e1, x+-dx e2 into second differences (..., 2)."""
    return (np.stack([h[..., 1] + h[..., 2], h[..., 3] + h[..., 4]], axis=-1) - 2.0 * h[..., :1]) / (dx * dx)


class GaussianMixture:
    """Eq. 2.26: a weighted sum of normalized 2-D Gaussian pdfs (full or diagonal covariances).

    ``weights`` (K,), ``means`` (K, 2), ``covariances`` (K, 2, 2) symmetric positive definite.
    ``bounds`` is the surveyed area (defaults to the means +- 4 standard deviations).
    """

    def __init__(self, weights, means, covariances, bounds: Bounds | None = None):
        w = np.array(weights, dtype=float).reshape(-1)
        mu = np.array(means, dtype=float)
        cov = np.array(covariances, dtype=float)
        k = w.shape[0]
        if k == 0:
            raise MapError("gaussian mixture: no components")
        if mu.shape != (k, 2):
            raise MapError(f"gaussian mixture: means must have shape ({k}, 2), got {mu.shape}")
        if cov.shape != (k, 2, 2):
            raise MapError(f"gaussian mixture: covariances must have shape ({k}, 2, 2), got {cov.shape}")
        for name, arr in (("weights", w), ("means", mu), ("covariances", cov)):
            if not np.all(np.isfinite(arr)):
                raise MapError(f"gaussian mixture: {name} contain NaN or infinity")
        if np.any(w < 0):
            raise MapError(f"gaussian mixture: negative weight {w[w < 0][0]:g} (component {int(np.argmax(w < 0))})")
        if not w.sum() > 0:
            raise MapError("gaussian mixture: total weight is zero")
        if not np.allclose(cov, np.swapaxes(cov, 1, 2), rtol=1e-9, atol=1e-12):
            bad = int(np.argmax(~np.isclose(cov[:, 0, 1], cov[:, 1, 0])))
            raise MapError(f"gaussian mixture: covariance of component {bad} is not symmetric")
        det = cov[:, 0, 0] * cov[:, 1, 1] - cov[:, 0, 1] * cov[:, 1, 0]
        bad = np.flatnonzero((cov[:, 0, 0] <= 0) | (det <= 0))
        if bad.size:
            raise MapError(f"gaussian mixture: covariance of component {bad[0]} is not positive definite")
        self.weights = w
        self.means = mu
        self.covariances = cov
        self.precisions = np.linalg.inv(cov)  # Sigma^-1, (K, 2, 2)
        self._coef = w / (2.0 * np.pi * np.sqrt(det))  # w_k N(mu_k; mu_k, Sigma_k)
        # Unique entries of the precisions for fast quadratic forms.
        self._pa = self.precisions[:, 0, 0].copy()
        self._pb = self.precisions[:, 0, 1].copy()
        self._pc = self.precisions[:, 1, 1].copy()
        if bounds is None:
            spread = 4.0 * np.sqrt(np.stack([cov[:, 0, 0], cov[:, 1, 1]], axis=1))
            lo, hi = (mu - spread).min(axis=0), (mu + spread).max(axis=0)
            bounds = (lo[0], hi[0], lo[1], hi[1])
        self.bounds = _check_bounds(bounds, "gaussian mixture")

    @classmethod
    def from_std(cls, weights, means, stds, bounds: Bounds | None = None) -> "GaussianMixture":
        """Diagonal mixture from per-axis standard deviations ``stds`` (K, 2) (the thesis case)."""
        s = np.array(stds, dtype=float)
        if s.ndim != 2 or s.shape[1] != 2:
            raise MapError(f"gaussian mixture: stds must have shape (K, 2), got {s.shape}")
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise MapError("gaussian mixture: standard deviations must be positive and finite")
        cov = np.zeros((s.shape[0], 2, 2))
        cov[:, 0, 0] = s[:, 0] ** 2
        cov[:, 1, 1] = s[:, 1] ** 2
        return cls(weights, means, cov, bounds)

    def __len__(self) -> int:
        return self.weights.shape[0]

    def __repr__(self) -> str:
        return f"GaussianMixture({len(self)} components, bounds={list(self.bounds)})"

    # -- core evaluation -------------------------------------------------------------
    def _terms(self, pts: np.ndarray):
        """Per point and component: offsets d = x - mu (n, K, 2) and c_k exp(-d'Pd/2) (n, K)."""
        d = pts[:, None, :] - self.means[None, :, :]
        d0, d1 = d[..., 0], d[..., 1]
        q = self._pa * d0 * d0 + 2.0 * self._pb * d0 * d1 + self._pc * d1 * d1
        return d0, d1, self._coef * np.exp(-0.5 * q)

    def _chunks(self, n: int):
        step = max(1, _CHUNK_ELEMENTS // len(self))
        for start in range(0, n, step):
            yield slice(start, min(n, start + step))

    def value(self, xy) -> np.ndarray:
        """Eq. 2.26: h at points ``xy`` (..., 2) -> (...)."""
        pts = _as_points(xy)
        flat = pts.reshape(-1, 2)
        out = np.empty(flat.shape[0])
        for sl in self._chunks(flat.shape[0]):
            out[sl] = self._terms(flat[sl])[2].sum(axis=1)
        return out.reshape(pts.shape[:-1])

    def gradient(self, xy) -> np.ndarray:
        """Analytic gradient: sum_k -w_k N_k Sigma_k^-1 (x - mu_k), shape (..., 2)."""
        pts = _as_points(xy)
        flat = pts.reshape(-1, 2)
        out = np.empty_like(flat)
        for sl in self._chunks(flat.shape[0]):
            d0, d1, e = self._terms(flat[sl])
            out[sl, 0] = -(e * (self._pa * d0 + self._pb * d1)).sum(axis=1)
            out[sl, 1] = -(e * (self._pb * d0 + self._pc * d1)).sum(axis=1)
        return out.reshape(pts.shape)

    def hessian(self, xy) -> np.ndarray:
        """Analytic Hessian: sum_k w_k N_k (P d d^T P - P), P = Sigma_k^-1, shape (..., 2, 2)."""
        pts = _as_points(xy)
        flat = pts.reshape(-1, 2)
        out = np.empty((flat.shape[0], 2, 2))
        for sl in self._chunks(flat.shape[0]):
            d0, d1, e = self._terms(flat[sl])
            g0 = self._pa * d0 + self._pb * d1
            g1 = self._pb * d0 + self._pc * d1
            out[sl, 0, 0] = (e * (g0 * g0 - self._pa)).sum(axis=1)
            out[sl, 0, 1] = out[sl, 1, 0] = (e * (g0 * g1 - self._pb)).sum(axis=1)
            out[sl, 1, 1] = (e * (g1 * g1 - self._pc)).sum(axis=1)
        return out.reshape(pts.shape[:-1] + (2, 2))

    def value_gradient_hessian(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        """h, grad h and the Hessian at one point ``x`` (2,), from a single pass."""
        d0, d1, e = self._terms(_as_points(x).reshape(1, 2))
        d0, d1, e = d0[0], d1[0], e[0]
        g0 = self._pa * d0 + self._pb * d1
        g1 = self._pb * d0 + self._pc * d1
        grad = np.array([-(e @ g0), -(e @ g1)])
        hnn, hne, hee = e @ (g0 * g0 - self._pa), e @ (g0 * g1 - self._pb), e @ (g1 * g1 - self._pc)
        return float(e.sum()), grad, np.array([[hnn, hne], [hne, hee]])

    def second_differences(self, xy, dx: float | None = None) -> np.ndarray:
        """Eq. 2.35: (h(x + dx e_i) - 2 h(x) + h(x - dx e_i)) / dx^2 per axis, shape (..., 2).

        ``dx`` defaults to 0.1 m (SPEC §4: user-set on a continuous map).
        """
        dx = 0.1 if dx is None else float(dx)
        if not dx > 0:
            raise ValueError(f"second difference step must be positive, got {dx}")
        pts = _as_points(xy)
        offsets = np.array([[0.0, 0.0], [dx, 0.0], [-dx, 0.0], [0.0, dx], [0.0, -dx]])
        return _second_differences_dx_sq(self.value(pts[..., None, :] + offsets), dx)

    def discretize(self, resolution: float, bounds: Bounds | None = None) -> "GridMap":
        """Definition 8: sample the mixture on a grid of cell ``resolution`` over ``bounds``."""
        res = float(resolution)
        if not np.isfinite(res) or res <= 0:
            raise MapError(f"discretize: resolution must be a positive number, got {resolution!r}")
        b = self.bounds if bounds is None else _check_bounds(bounds, "discretize")
        n_north = int(np.floor((b[1] - b[0]) / res + 1e-9)) + 1
        n_east = int(np.floor((b[3] - b[2]) / res + 1e-9)) + 1
        north = b[0] + res * np.arange(n_north)
        east = b[2] + res * np.arange(n_east)
        values = np.empty((n_north, n_east))
        rows = max(1, _CHUNK_ELEMENTS // max(1, n_east * len(self)))
        for start in range(0, n_north, rows):
            nn, ee = np.meshgrid(north[start : start + rows], east, indexing="ij")
            values[start : start + rows] = self.value(np.stack([nn, ee], axis=-1))
        grid = GridMap(values, (b[0], b[2]), res)
        grid.source = self  # the oracle of a discretized mixture is the mixture's (SPEC §4)
        return grid


class GridMap:
    """Definition 8: ``values[i, j] = h(origin + (i D, j D))``, i along north, j along east.

    ``origin`` is the (north, east) of cell [0, 0]; ``resolution`` the cell size D in metres.
    Off-grid queries interpolate bilinearly (eq. 2.37–2.39) between the four neighbouring
    cells; points outside the grid are clamped to its edge.
    """

    def __init__(self, values, origin=(0.0, 0.0), resolution: float = 1.0):
        v = np.array(values, dtype=float)
        if v.ndim != 2:
            raise MapError(f"grid map: values must be a 2-D array, got {v.ndim} dimension(s) of shape {v.shape}")
        if v.shape[0] < 4 or v.shape[1] < 4:
            raise MapError(f"grid map: need at least 4x4 cells, got {v.shape[0]}x{v.shape[1]}")
        if not np.all(np.isfinite(v)):
            i, j = np.argwhere(~np.isfinite(v))[0]
            raise MapError(f"grid map: value at cell ({i}, {j}) is {v[i, j]} (NaN or infinity)")
        if np.any(v < 0):
            i, j = np.argwhere(v < 0)[0]
            raise MapError(f"grid map: negative value {v[i, j]:g} at cell ({i}, {j})")
        if not v.sum() > 0:
            raise MapError("grid map: total mass is zero (all values are 0)")
        o = np.array(origin, dtype=float).reshape(-1)
        if o.shape != (2,) or not np.all(np.isfinite(o)):
            raise MapError(f"grid map: origin must be 2 finite numbers, got {origin!r}")
        res = float(resolution)
        if not np.isfinite(res) or res <= 0:
            raise MapError(f"grid map: resolution must be a positive number, got {resolution!r}")
        self.values = v
        self.origin = o
        self.resolution = res
        n0, n1 = v.shape
        self.bounds: Bounds = (o[0], o[0] + (n0 - 1) * res, o[1], o[1] + (n1 - 1) * res)
        # Padded copy so a 4x4 stencil never leaves the array (edge cells repeated).
        self._padded = np.pad(v, 2, mode="edge")
        self.source: object | None = None  # the mixture this grid was sampled from, if any

    def __repr__(self) -> str:
        return f"GridMap({self.values.shape[0]}x{self.values.shape[1]}, D={self.resolution}, bounds={list(self.bounds)})"

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        """North and east coordinates of the grid nodes (1-D arrays)."""
        n0, n1 = self.values.shape
        return self.origin[0] + self.resolution * np.arange(n0), self.origin[1] + self.resolution * np.arange(n1)

    def _locate(self, pts: np.ndarray):
        """Cell index (i, j) of the lower-left node and fractions (s, t) in [0, 1]."""
        n0, n1 = self.values.shape
        u = np.clip((pts[..., 0] - self.origin[0]) / self.resolution, 0.0, n0 - 1)
        w = np.clip((pts[..., 1] - self.origin[1]) / self.resolution, 0.0, n1 - 1)
        i = np.minimum(np.floor(u).astype(np.intp), n0 - 2)
        j = np.minimum(np.floor(w).astype(np.intp), n1 - 2)
        return i, j, u - i, w - j

    def _patch(self, i, j) -> np.ndarray:
        """Values of the 4x4 nodes (i-1..i+2, j-1..j+2) around each cell, shape (..., 4, 4)."""
        r = np.arange(4)
        rows = (i + 1)[..., None, None] + r[:, None]
        cols = (j + 1)[..., None, None] + r[None, :]
        return self._padded[rows, cols]

    @staticmethod
    def _blend(c00, c10, c01, c11, s, t):
        """Eq. 2.37–2.39: bilinear blend of the quantities at nodes (i, j), (i+1, j), (i, j+1),
        (i+1, j+1); ``s``, ``t`` are the point's fractions inside the cell along north, east."""
        return (1 - t) * ((1 - s) * c00 + s * c10) + t * ((1 - s) * c01 + s * c11)

    def value(self, xy) -> np.ndarray:
        """Bilinear interpolation of the cell values, shape (...)."""
        pts = _as_points(xy)
        i, j, s, t = self._locate(pts)
        p = self._patch(i, j)
        return self._blend(p[..., 1, 1], p[..., 2, 1], p[..., 1, 2], p[..., 2, 2], s, t)

    def _node_gradients(self, p: np.ndarray) -> np.ndarray:
        """Eq. 2.28 at the 4 inner nodes of each patch: (..., 2, 2, 2) [node_i, node_j, axis]."""
        g0 = (p[..., 2:4, 1:3] - p[..., 0:2, 1:3]) / (2.0 * self.resolution)
        g1 = (p[..., 1:3, 2:4] - p[..., 1:3, 0:2]) / (2.0 * self.resolution)
        return np.stack([g0, g1], axis=-1)

    def gradient(self, xy) -> np.ndarray:
        """Pseudo-gradient of eq. 2.28 at the nodes, interpolated bilinearly, shape (..., 2)."""
        pts = _as_points(xy)
        i, j, s, t = self._locate(pts)
        g = self._node_gradients(self._patch(i, j))
        s, t = s[..., None], t[..., None]
        return self._blend(g[..., 0, 0, :], g[..., 1, 0, :], g[..., 0, 1, :], g[..., 1, 1, :], s, t)

    def second_differences(self, xy, dx: float | None = None) -> np.ndarray:
        """Second differences with step D at the nodes, interpolated bilinearly (§2.4.2.A).

        ``dx`` is ignored on a grid: the step is the grid resolution (SPEC §4).
        """
        pts = _as_points(xy)
        i, j, s, t = self._locate(pts)
        p = self._patch(i, j)
        c = p[..., 1:3, 1:3]
        d0 = p[..., 2:4, 1:3] + p[..., 0:2, 1:3] - 2.0 * c
        d1 = p[..., 1:3, 2:4] + p[..., 1:3, 0:2] - 2.0 * c
        d = np.stack([d0, d1], axis=-1) / (self.resolution**2)
        s, t = s[..., None], t[..., None]
        return self._blend(d[..., 0, 0, :], d[..., 1, 0, :], d[..., 0, 1, :], d[..., 1, 1, :], s, t)

    def hessian(self, xy) -> np.ndarray:
        """Finite-difference Hessian at the nodes (step D), interpolated bilinearly, (..., 2, 2)."""
        pts = _as_points(xy)
        i, j, s, t = self._locate(pts)
        p = self._patch(i, j)
        c = p[..., 1:3, 1:3]
        D2 = self.resolution**2
        hnn = (p[..., 2:4, 1:3] + p[..., 0:2, 1:3] - 2.0 * c) / D2
        hee = (p[..., 1:3, 2:4] + p[..., 1:3, 0:2] - 2.0 * c) / D2
        hne = (p[..., 2:4, 2:4] - p[..., 2:4, 0:2] - p[..., 0:2, 2:4] + p[..., 0:2, 0:2]) / (4.0 * D2)
        H = np.stack([np.stack([hnn, hne], -1), np.stack([hne, hee], -1)], -2)  # (..., 2, 2, 2, 2)
        s, t = s[..., None, None], t[..., None, None]
        return self._blend(H[..., 0, 0, :, :], H[..., 1, 0, :, :], H[..., 0, 1, :, :], H[..., 1, 1, :, :], s, t)

    def value_gradient_hessian(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        """Value, pseudo-gradient and finite-difference Hessian at one point ``x`` (2,)."""
        x = _as_points(x).reshape(2)
        return float(self.value(x)), self.gradient(x), self.hessian(x)

    def total_mass(self) -> float:
        """Integral of the map over its bounds (cell sum times cell area)."""
        return float(self.values.sum() * self.resolution**2)


def random_mixture(
    n: int,
    rng: np.random.Generator,
    mean_range: tuple[float, float] = (-10.0, 10.0),
    std_range: tuple[float, float] | None = None,
    var_range: tuple[float, float] = (1.0, 21.0),
    bounds: Bounds | None = None,
) -> GaussianMixture:
    """The thesis protocol of Test 4/5 (SPEC §4): ``n`` equal-weight diagonal Gaussians.

    Means uniform in ``mean_range`` per axis. Per-axis variances uniform in ``var_range``
    (SPEC choice), or per-axis standard deviations uniform in ``std_range`` when it is given
    (the harder reading of the thesis's words).
    """
    if n < 1:
        raise ValueError(f"random_mixture: need at least one component, got {n}")
    means = rng.uniform(mean_range[0], mean_range[1], size=(n, 2))
    if std_range is not None:
        stds = rng.uniform(std_range[0], std_range[1], size=(n, 2))
    else:
        stds = np.sqrt(rng.uniform(var_range[0], var_range[1], size=(n, 2)))
    return GaussianMixture.from_std(np.full(n, 1.0 / n), means, stds, bounds)


def load_map(path) -> "UncertaintyMap":
    """Read a map file (YAML mixture or grid, .npy, .npz, .csv); see ``companion.map_io``."""
    from companion.map_io import load_map as _load

    return _load(path)
