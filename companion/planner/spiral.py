"""§3.3.1.B states 3 and 4: the quadratic least-squares fit and the CLV spiral.

State 3 fits ``h ~ [x y] Q [x y]^T + d x + e y + f`` on the ``(2 k + 1)^2`` cells around a
point (eq. 3.20–3.21; ``k = 5``, the cell is ``fit_cell_m`` on a continuous map and the grid's
resolution on a raster) and turns ``Q`` into the spiral's shape (eq. 3.23 with SPEC §5's
choices: eigen-pairs of ``-Q``, ``a * b = 1``, a circle when ``-Q`` is not positive definite).
State 4 discretizes the constant-linear-velocity spiral of eq. 3.24–3.25.

Pure numerics: any map with a vectorized ``value(xy)`` works (mixture, grid, residual map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["QuadraticFit", "SpiralShape", "fit_quadratic", "spiral_shape", "ClvSpiral", "fit_cell"]


@dataclass(frozen=True)
class SpiralShape:
    """Eq. 3.23: semi-axes ``a``, ``b`` (normalized ``a * b = 1``) and rotation ``alpha`` (rad)."""

    a: float
    b: float
    alpha: float
    elliptic: bool  # False: -Q was not positive definite and the shape is a circle


@dataclass(frozen=True)
class QuadraticFit:
    """Eq. 3.21 fitted around ``point``: ``Q`` (2x2), linear ``d``, ``e``, constant ``f``.

    ``center`` is the maximum of the fitted quadratic when it lies inside the fit window,
    else ``point``; ``shape`` the spiral shape of eq. 3.23.
    """

    point: np.ndarray
    Q: np.ndarray
    d: float
    e: float
    f: float
    half_width_m: float
    center: np.ndarray
    shape: SpiralShape


def fit_cell(umap, fit_cell_m: float) -> float:
    """The fit's cell: the raster's resolution on a grid map, ``fit_cell_m`` otherwise."""
    res = getattr(umap, "resolution", None)
    return float(res) if res is not None else float(fit_cell_m)


def spiral_shape(Q) -> SpiralShape:
    """Eq. 3.23 (SPEC §5 choices): axes from the eigen-pairs of ``-Q`` (l1 < l2), a*b = 1.

    ``a = 1/sqrt(l1)`` along l1's eigenvector (the flatter direction), ``b = 1/sqrt(l2)``,
    ``alpha`` = angle of that eigenvector in the (north, east) plane, in (-pi/2, pi/2].
    Normalized to ``a * b = 1`` (SPEC §5 choice). If ``-Q`` is not positive definite: a circle.
    """
    M = -np.asarray(Q, dtype=float)
    M = 0.5 * (M + M.T)
    lam, vec = np.linalg.eigh(M)  # ascending: lam[0] = l1 < l2
    if not (np.all(np.isfinite(lam)) and lam[0] > 0):
        return SpiralShape(1.0, 1.0, 0.0, False)
    a, b = 1.0 / math.sqrt(lam[0]), 1.0 / math.sqrt(lam[1])
    scale = math.sqrt(a * b)
    v = vec[:, 0]
    alpha = math.atan2(v[1], v[0])
    if alpha <= -math.pi / 2:
        alpha += math.pi
    elif alpha > math.pi / 2:
        alpha -= math.pi
    return SpiralShape(a / scale, b / scale, alpha, True)


def fit_quadratic(umap, point, half_width_cells: int = 5, cell: float = 0.1) -> QuadraticFit:
    """Eq. 3.20–3.21: least-squares quadratic on the (2k+1)^2 cells around ``point``.

    Coordinates are relative to ``point``; solved in closed form from the normal equations
    (via ``lstsq`` for conditioning). The fitted centre is the quadratic's stationary point
    ``-(2Q)^-1 [d, e]`` when ``-Q`` is positive definite and it lies inside the window.
    """
    p = np.asarray(point, dtype=float).reshape(2)
    k = int(half_width_cells)
    if k < 1 or not cell > 0:
        raise ValueError(f"fit window needs k >= 1 and cell > 0, got k={k}, cell={cell}")
    offs = cell * np.arange(-k, k + 1, dtype=float)
    X, Y = np.meshgrid(offs, offs, indexing="ij")
    x, y = X.ravel(), Y.ravel()
    h = np.asarray(umap.value(np.stack([x + p[0], y + p[1]], axis=-1)), dtype=float).ravel()
    A = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], axis=1)
    # Scale the columns so the normal equations are well conditioned for tiny cells.
    colscale = np.abs(A).max(axis=0)
    beta = np.linalg.lstsq(A / colscale, h, rcond=None)[0] / colscale
    qa, qb, qc, d, e, f = (float(v) for v in beta)
    Q = np.array([[qa, qb / 2.0], [qb / 2.0, qc]])
    shape = spiral_shape(Q)
    center = p.copy()
    if shape.elliptic:
        stationary = np.linalg.solve(-2.0 * Q, np.array([d, e]))
        if np.all(np.abs(stationary) <= k * cell):
            center = p + stationary
    return QuadraticFit(p, Q, d, e, f, k * cell, center, shape)


class ClvSpiral:
    """Eq. 3.24–3.25: the constant-linear-velocity spiral around ``center``.

    ``point(gamma) = center + R(alpha) [a r cos(theta), b r sin(theta)]`` with
    ``r = sqrt(Dr V gamma / pi)``, ``theta = sqrt(4 pi V gamma / Dr)``; ``gamma = 0, 1, 2, ...``
    Consecutive points of a circular spiral are ``V`` apart and each turn adds ``Dr`` to the radius.
    """

    def __init__(self, center, shape: SpiralShape, speed: float = 1.0, radius_step: float = 2.0):
        if not (speed > 0 and radius_step > 0):
            raise ValueError(f"spiral needs V > 0 and Dr > 0, got V={speed}, Dr={radius_step}")
        self.center = np.asarray(center, dtype=float).reshape(2).copy()
        self.shape = shape
        self.speed = float(speed)
        self.radius_step = float(radius_step)
        c, s = math.cos(shape.alpha), math.sin(shape.alpha)
        self._rot = np.array([[c, -s], [s, c]])

    def radius(self, gamma: float) -> float:
        """Eq. 3.25: r(gamma) = sqrt(Dr V gamma / pi)."""
        return math.sqrt(self.radius_step * self.speed * gamma / math.pi)

    def angle(self, gamma: float) -> float:
        """Eq. 3.25: theta(gamma) = sqrt(4 pi V gamma / Dr)."""
        return math.sqrt(4.0 * math.pi * self.speed * gamma / self.radius_step)

    def point(self, gamma: float) -> np.ndarray:
        """Eq. 3.24: the spiral point at ``gamma``."""
        r, th = self.radius(gamma), self.angle(gamma)
        local = np.array([self.shape.a * r * math.cos(th), self.shape.b * r * math.sin(th)])
        return self.center + self._rot @ local

    def points(self, gammas) -> np.ndarray:
        """Eq. 3.24 at many ``gammas`` (n,) -> (n, 2)."""
        g = np.asarray(gammas, dtype=float)
        r = np.sqrt(self.radius_step * self.speed * g / math.pi)
        th = np.sqrt(4.0 * math.pi * self.speed * g / self.radius_step)
        local = np.stack([self.shape.a * r * np.cos(th), self.shape.b * r * np.sin(th)], axis=-1)
        return self.center + local @ self._rot.T

    def semi_axes_at(self, gamma: float) -> tuple[float, float]:
        """Semi-axes of the ellipse the spiral has reached at ``gamma`` (for plots)."""
        r = self.radius(gamma)
        return self.shape.a * r, self.shape.b * r
