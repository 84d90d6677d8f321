"""§3.3.1.B states 3 and 4: the quadratic least-squares fit and the CLV spiral.

State 3 fits ``h ~ [x y] Q [x y]^T + d x + e y + f`` on the ``(2 k + 1)^2`` cells around a
point (eq. 3.20–3.21; ``k = 5``, the cell is ``fit_cell_m`` on a continuous map and the grid's
resolution on a raster) and turns ``Q`` into the spiral's shape (eq. 3.23 with SPEC §5's
choices: eigen-pairs of ``-Q``, ``a * b = 1``, a circle when ``-Q`` is not positive definite).
State 4 discretizes the constant-linear-velocity spiral of eq. 3.24–3.25; the coverage mode's
``StadiumSpiral`` (our choice, issue 4) keeps its rings the sensor's swath apart everywhere.

Pure numerics: any map with a vectorized ``value(xy)`` works (mixture, grid, residual map).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["QuadraticFit", "SpiralShape", "fit_quadratic", "spiral_shape", "ClvSpiral", "StadiumSpiral", "fit_cell"]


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

    def extent(self, gamma: float) -> float:
        """The largest semi-axis reached at ``gamma`` (m)."""
        return self.radius(gamma) * max(self.shape.a, self.shape.b)

    def core_point(self, p) -> np.ndarray:
        """The point of the spiral's core nearest ``p``: its centre."""
        return self.center


class StadiumSpiral:
    """Coverage mode's spiral (our choice, issue 4): rings a constant ``Dr`` apart everywhere.

    The elliptic CLV spiral of eq. 3.24 with ``a * b = 1`` has rings ``Dr a`` apart along its
    major axis and ``Dr b`` along its minor one: gaps for a sensor of swath ``Dr`` on one axis,
    overlap on the other. This spiral winds around a *core segment* of half-length
    ``half_length`` along the fit's major axis (angle ``shape.alpha``), at a distance
    ``rho`` from the segment that grows by ``Dr`` per turn: each ring is the stadium (segment
    offset by ``rho``) and consecutive rings are exactly ``Dr`` apart in every direction, while
    the rings stay elongated like the peak's contours. ``half_length = 0`` is the circular CLV
    spiral (an Archimedean spiral with pitch ``Dr``).

    ``point(gamma)``, ``gamma = 0, 1, 2, ...``: the point ``gamma V`` metres of arc length from
    the centre (the path first runs from the centre to the segment's end, then winds
    counter-clockwise), so consecutive points are ``V`` apart along the spiral. The same
    interface as ``ClvSpiral`` (``center``, ``shape``, ``speed``, ``radius_step``, ``radius``,
    ``semi_axes_at``, ``extent``, ``core_point``).
    """

    _SUBSTEPS = 8  # integration substeps per point on the arcs

    def __init__(self, center, shape: SpiralShape, half_length: float, speed: float = 1.0, radius_step: float = 2.0):
        if not (speed > 0 and radius_step > 0 and half_length >= 0):
            raise ValueError(
                f"stadium spiral needs V > 0, Dr > 0, half length >= 0, got V={speed}, Dr={radius_step}, l={half_length}"
            )
        self.center = np.asarray(center, dtype=float).reshape(2).copy()
        self.shape = shape
        self.half_length = float(half_length)
        self.speed = float(speed)
        self.radius_step = float(radius_step)
        c, s = math.cos(shape.alpha), math.sin(shape.alpha)
        self._rot = np.array([[c, -s], [s, c]])
        # local (major, minor) coordinates and offset rho of the points generated so far
        self._local: list[tuple[float, float]] = [(0.0, 0.0)]
        self._rho: list[float] = [0.0]
        # generator state: piece 0 = run out along the segment, then per turn
        # 1 right arc, 2 top straight, 3 left arc, 4 bottom straight; theta = cumulative angle
        self._piece, self._theta, self._x = 0, 0.0, 0.0

    def _rho_at(self, theta: float) -> float:
        return self.radius_step * theta / (2.0 * math.pi)

    def _advance(self, dist: float) -> None:
        """Move ``dist`` metres of arc length along the spiral and record the point."""
        l, c = self.half_length, self.radius_step / (2.0 * math.pi)
        left = dist
        while left > 1e-12:
            if self._piece == 0:  # centre -> (l, 0)
                step = min(left, l - self._x)
                self._x += step
                left -= step
                if self._x >= l - 1e-12:
                    self._piece, self._x = 1, 0.0
                continue
            turn_end = (2.0 * math.pi) * math.floor(self._theta / (2.0 * math.pi) + 1e-12)
            if self._piece in (1, 3):  # arcs: theta from turn_end (+pi for the left one) over pi
                stop = turn_end + (math.pi if self._piece == 1 else 2.0 * math.pi)
                h = left / self._SUBSTEPS
                while left > 1e-12 and self._theta < stop - 1e-12:
                    rho = self._rho_at(self._theta)
                    speed = math.hypot(rho, c)
                    dth = min(min(h, left) / max(speed, 1e-9), stop - self._theta)
                    rho_mid = self._rho_at(self._theta + 0.5 * dth)
                    ds = math.hypot(rho_mid, c) * dth
                    self._theta += dth
                    left -= ds
                if self._theta >= stop - 1e-12:
                    self._theta = stop
                    self._piece = self._piece + 1
                    self._x = 0.0
                continue
            # straights: top (piece 2) from +l to -l, bottom (piece 4) from -l to +l
            step = min(left, 2.0 * l - self._x)
            self._x += step
            left -= step
            if self._x >= 2.0 * l - 1e-12:
                self._piece = 3 if self._piece == 2 else 1
                self._x = 0.0
        self._local.append(self._position())
        self._rho.append(self._rho_at(self._theta) if self._piece else 0.0)

    def _position(self) -> tuple[float, float]:
        l = self.half_length
        if self._piece == 0:
            return self._x, 0.0
        rho = self._rho_at(self._theta)
        phi = self._theta - 0.5 * math.pi
        if self._piece == 1:
            return l + rho * math.cos(phi), rho * math.sin(phi)
        if self._piece == 3:
            return -l + rho * math.cos(phi), rho * math.sin(phi)
        if self._piece == 2:
            return l - self._x, rho
        return -l + self._x, -rho

    def _ensure(self, n: int) -> None:
        while len(self._local) <= n:
            self._advance(self.speed)

    def _interp(self, gamma: float, table: list) -> float | tuple:
        g = max(0.0, float(gamma))
        k = int(math.floor(g))
        self._ensure(k + 1)
        t = g - k
        a, b = table[k], table[k + 1]
        if isinstance(a, tuple):
            return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
        return a + t * (b - a)

    def radius(self, gamma: float) -> float:
        """The distance ``rho`` of the ring at ``gamma`` from the core segment."""
        return float(self._interp(gamma, self._rho))

    def point(self, gamma: float) -> np.ndarray:
        return self.center + self._rot @ np.asarray(self._interp(gamma, self._local), dtype=float)

    def points(self, gammas) -> np.ndarray:
        g = np.asarray(gammas, dtype=float).reshape(-1)
        return np.array([self.point(x) for x in g]).reshape(-1, 2)

    def semi_axes_at(self, gamma: float) -> tuple[float, float]:
        """Semi-axes of the stadium reached at ``gamma``: (half_length + rho, rho) (for plots)."""
        r = self.radius(gamma)
        return self.half_length + r, r

    def extent(self, gamma: float) -> float:
        return self.half_length + self.radius(gamma)

    def core_point(self, p) -> np.ndarray:
        """The point of the core segment nearest ``p``."""
        d = self._rot.T @ (np.asarray(p, dtype=float).reshape(2) - self.center)
        x = min(max(float(d[0]), -self.half_length), self.half_length)
        return self.center + self._rot @ np.array([x, 0.0])
