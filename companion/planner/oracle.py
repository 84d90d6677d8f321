"""Algorithm 2.3: the GM oracle, curvature bounds (L, m) of an uncertainty map.

For each Gaussian component the curvature magnitudes at its mean are the eigenvalues of
``w_k N(mu_k; mu_k, Sigma_k) Sigma_k^-1`` (for a diagonal Sigma = diag(s1^2, s2^2) these are
``w_k / (2 pi) * [1/(s1^3 s2), 1/(s2^3 s1)]``). ``L`` is the largest over all components and
``m`` the smallest (SPEC §4 erratum: ``m`` starts at +infinity, not 0).
"""

from __future__ import annotations

import numpy as np

from companion.maps import GaussianMixture, GridMap

__all__ = ["gm_oracle", "grid_oracle", "map_oracle"]


def gm_oracle(gm: GaussianMixture) -> tuple[float, float]:
    """Algorithm 2.3 (with the SPEC §4 erratum): ``(L, m)`` of a Gaussian mixture."""
    L, m = 0.0, np.inf  # erratum: m starts at +inf
    det = np.linalg.det(gm.covariances)
    for w, prec, d in zip(gm.weights, gm.precisions, det):
        if w <= 0:
            continue  # a zero-weight component adds no curvature
        peak = w / (2.0 * np.pi * np.sqrt(d))
        eig = peak * np.linalg.eigvalsh(prec)
        L = max(L, float(eig.max()))
        m = min(m, float(eig.min()))
    return L, m


def grid_oracle(grid: GridMap) -> tuple[float, float]:
    """Curvature bounds of a raster without a known mixture behind it.

    The analogue of Algorithm 2.3 for a grid: at every strict local maximum of the raster the
    curvature magnitudes are the eigenvalues of the negated finite-difference Hessian there;
    ``L`` and ``m`` are their largest and smallest positive values. A raster with no strict
    interior peak falls back to the largest curvature anywhere (then ``m = L / 10``).
    """
    v = grid.values
    D = grid.resolution
    c = v[1:-1, 1:-1]
    peaks = (
        (c > v[:-2, 1:-1]) & (c >= v[2:, 1:-1]) & (c > v[1:-1, :-2]) & (c >= v[1:-1, 2:])
    )
    hnn = (v[2:, 1:-1] - 2 * c + v[:-2, 1:-1]) / D**2
    hee = (v[1:-1, 2:] - 2 * c + v[1:-1, :-2]) / D**2
    hne = (v[2:, 2:] - v[2:, :-2] - v[:-2, 2:] + v[:-2, :-2]) / (4 * D**2)
    idx = np.nonzero(peaks)
    if idx[0].size:
        H = np.stack([np.stack([hnn[idx], hne[idx]], -1), np.stack([hne[idx], hee[idx]], -1)], -2)
        eig = -np.linalg.eigvalsh(H)  # curvature magnitudes at the peaks
        eig = eig[eig > 0]
        if eig.size:
            return float(eig.max()), float(eig.min())
    L = float(max(np.abs(hnn).max(), np.abs(hee).max()))
    if not L > 0:
        raise ValueError("grid oracle: the raster has no curvature (constant map)")
    return L, L / 10.0


def map_oracle(umap) -> tuple[float, float]:
    """``(L, m)`` for any map: Algorithm 2.3 on a mixture, its grid analogue on a raster.

    A ``GridMap`` made by ``GaussianMixture.discretize`` keeps a reference to its mixture in
    ``source`` and uses Algorithm 2.3 on it, as the thesis does for its discrete tests.
    """
    if isinstance(umap, GaussianMixture):
        return gm_oracle(umap)
    source = getattr(umap, "source", None)
    if isinstance(source, GaussianMixture):
        return gm_oracle(source)
    if isinstance(umap, GridMap):
        return grid_oracle(umap)
    raise TypeError(f"no oracle for a map of type {type(umap).__name__}")
