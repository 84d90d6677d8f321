"""Eq. 2.26: Gaussian mixtures with analytic value, gradient and Hessian, and the thesis's
random mixtures (SPEC §4). Vectorized over ``(..., 2)`` arrays and chunked so that a large
mixture over a large grid runs in bounded memory."""

from __future__ import annotations

import numpy as np

from companion.errors import MapError
from companion.maps.base import Bounds, as_points as _as_points, check_bounds as _check_bounds
from companion.maps.grid import GridMap
from mavwire.safefile import FileStamp

__all__ = ["GaussianMixture", "random_mixture"]

# Points x components evaluated at once; bounds the temporaries of a chunked evaluation.
_CHUNK_ELEMENTS = 1 << 20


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
        self.file_stamp: FileStamp | None = None  # set by load_map: what file it was read from
        self.version: int | None = None  # the publisher's number of this map, if it gave one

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
