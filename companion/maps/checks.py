"""Numerical checks that a map is safe to plan and fly on (issue 14; SPEC §4).

``check_map`` refuses, with a ``MapError`` naming the map: values, gradients or Hessians that
are NaN or infinite anywhere on a lattice over the bounds (and at the mixture's means);
mixtures whose normalizing factors or total weight overflow, whose covariances are degenerate
(condition number above 1e12, or a standard deviation below 1e-6 of the bounds' extent);
maps with (almost) no mass inside their bounds (below ``MapLimits.min_mass_in_bounds`` of the
total); grids whose second differences overflow. Pure numerics: numpy in, no I/O.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtr

from companion.errors import MapError
from companion.maps.grid import GridMap
from companion.maps.limits import MapLimits
from companion.maps.mixture import GaussianMixture

__all__ = ["check_map"]

_LATTICE = 17  # points per axis of the lattice over the bounds
_MAX_MEANS = 256  # means evaluated (a sample of them for larger mixtures)
_MAX_CONDITION = 1e12
_MIN_STD_OF_EXTENT = 1e-6


def _lattice(b) -> np.ndarray:
    nn, ee = np.meshgrid(np.linspace(b[0], b[1], _LATTICE), np.linspace(b[2], b[3], _LATTICE), indexing="ij")
    return np.stack([nn, ee], axis=-1).reshape(-1, 2)


def _mixture_numerics(gm: GaussianMixture, what: str, limits: MapLimits) -> np.ndarray:
    """Checks of the parameters of a mixture; returns extra points to evaluate (its means)."""
    coef = gm._coef
    if not np.all(np.isfinite(coef)) or not math.isfinite(float(coef.sum())):
        raise MapError(f"{what}: weights / normalizing factors overflow (the map would be infinite)")
    eig = np.linalg.eigvalsh(gm.covariances)  # (K, 2) ascending
    b = gm.bounds
    extent = max(b[1] - b[0], b[3] - b[2])
    cond = eig[:, 1] / eig[:, 0]
    bad = np.flatnonzero(~(cond <= _MAX_CONDITION) | ~(np.sqrt(eig[:, 0]) >= _MIN_STD_OF_EXTENT * extent))
    if bad.size:
        k = int(bad[0])
        raise MapError(f"{what}: covariance of component {k} is degenerate (standard deviations "
                       f"{math.sqrt(eig[k, 0]):.3g} and {math.sqrt(eig[k, 1]):.3g} m over bounds {extent:.3g} m wide)")
    scale = coef * np.abs(gm.precisions).reshape(len(gm), -1).max(axis=1) ** 2 * extent**2
    if not np.all(np.isfinite(scale)) or not math.isfinite(float(scale.sum())):
        raise MapError(f"{what}: gradients or curvatures overflow (weights too large for the standard deviations)")
    if limits.min_mass_in_bounds > 0:
        sn = np.sqrt(gm.covariances[:, 0, 0])
        se = np.sqrt(gm.covariances[:, 1, 1])
        mu = gm.means
        pn = ndtr((b[1] - mu[:, 0]) / sn) - ndtr((b[0] - mu[:, 0]) / sn)
        pe = ndtr((b[3] - mu[:, 1]) / se) - ndtr((b[2] - mu[:, 1]) / se)
        w = gm.weights / gm.weights.max()
        upper = float((w * np.minimum(pn, pe)).sum() / w.sum())  # an upper bound of the mass inside
        if not upper >= limits.min_mass_in_bounds:
            raise MapError(f"{what}: (almost) no mass inside its bounds {list(b)} "
                           f"(at most {upper:.3g} of the total, need {limits.min_mass_in_bounds:g})")
    means = gm.means
    if len(means) > _MAX_MEANS:
        means = means[np.linspace(0, len(means) - 1, _MAX_MEANS).astype(int)]
    return np.clip(means, [b[0], b[2]], [b[1], b[3]])


def _grid_numerics(grid: GridMap, what: str) -> None:
    top = float(grid.values.max())
    if not (math.isfinite(float(grid.values.sum())) and math.isfinite(8.0 * top / grid.resolution**2)):
        raise MapError(f"{what}: values too large (sums or second differences overflow; largest {top:.3g})")


def _where(bad: np.ndarray, pts: np.ndarray) -> str:
    """The first lattice point flagged in ``bad`` (per point, or per point and axis)."""
    if bad.size < len(pts) or bad.size % len(pts):
        return "some point of its bounds"
    i = int(np.argmax(bad.reshape(len(pts), -1).any(axis=1)))
    return f"({pts[i, 0]:.4g}, {pts[i, 1]:.4g})"


def check_map(candidate, what: str = "map", limits: MapLimits | None = None):
    """Return ``candidate`` if it is a usable map, else raise ``MapError`` naming the problem.

    Any map must offer ``value``, ``gradient`` and finite non-empty ``bounds``; its value must
    be finite and >= 0 and its gradient finite on a lattice over the bounds. Overflows are
    findings, never warnings on stderr."""
    with np.errstate(all="ignore"):
        return _check(candidate, what, limits or MapLimits())


def _check(candidate, what: str, limits: MapLimits):
    for attr in ("value", "gradient", "bounds"):
        if not hasattr(candidate, attr):
            raise MapError(f"{what}: not a map (no {attr!r})")
    try:
        b = np.asarray(candidate.bounds, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise MapError(f"{what}: bounds are not numbers") from None
    if b.shape != (4,) or not np.all(np.isfinite(b)) or not (b[0] < b[1] and b[2] < b[3]):
        raise MapError(f"{what}: bad bounds {list(b)[:4]}")
    pts = _lattice(b)
    if isinstance(candidate, GaussianMixture):
        pts = np.concatenate([pts, _mixture_numerics(candidate, what, limits)])
    elif isinstance(candidate, GridMap):
        _grid_numerics(candidate, what)
    v = np.asarray(candidate.value(pts), dtype=float)
    g = np.asarray(candidate.gradient(pts), dtype=float)
    h = np.asarray(candidate.hessian(pts), dtype=float) if isinstance(candidate, (GaussianMixture, GridMap)) else g
    for name, arr in (("value", v), ("gradient", g), ("curvature", h)):
        if not np.all(np.isfinite(arr)):
            raise MapError(f"{what}: {name} is NaN or infinite at {_where(~np.isfinite(arr), pts)}")
    if np.any(v < 0):
        raise MapError(f"{what}: negative value {float(np.min(v)):.3g} at {_where(v < 0, pts)}")
    return candidate
