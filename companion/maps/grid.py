"""Definition 8: raster maps with the central-difference pseudo-gradient (eq. 2.28) and
bilinear interpolation between the four neighbouring cells (eq. 2.37-2.39). Every query reads
only a 4x4 patch around the point, so its cost does not depend on the size of the grid."""

from __future__ import annotations

import numpy as np

from companion.errors import MapError
from companion.maps.base import Bounds, as_points as _as_points
from mavwire.safefile import FileStamp

__all__ = ["GridMap"]

_STENCIL = np.arange(4)


def _immutable_float64(values) -> bool:
    """True for a native float64 array that is a read-only view of a ``bytes`` object."""
    if not (isinstance(values, np.ndarray) and values.dtype == np.float64 and values.dtype.isnative
            and not values.flags.writeable):
        return False
    base = values.base
    while isinstance(base, np.ndarray):
        base = base.base
    if isinstance(base, memoryview):
        base = base.obj
    return isinstance(base, bytes)


class GridMap:
    """Definition 8: ``values[i, j] = h(origin + (i D, j D))``, i along north, j along east.

    ``origin`` is the (north, east) of cell [0, 0]; ``resolution`` the cell size D in metres.
    Off-grid queries interpolate bilinearly (eq. 2.37–2.39) between the four neighbouring
    cells; points outside the grid are clamped to its edge.
    """

    def __init__(self, values, origin=(0.0, 0.0), resolution: float = 1.0):
        if _immutable_float64(values):
            v = values  # a read-only view of a file's bytes (``maps.readers``): nobody can change it
        else:
            v = np.array(values, dtype=float)  # our own copy (the caller's array may change)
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
        # A 4x4 stencil reads edge cells repeated past the border (indices clamped, no padded
        # copy: a 5000^2 grid would hold 400 MB instead of 200).
        self._rows_max, self._cols_max = n0 - 1, n1 - 1
        self.source: object | None = None  # the mixture this grid was sampled from, if any
        self.file_stamp: FileStamp | None = None  # set by load_map: what file this grid was read from
        self.version: int | None = None  # the publisher's number of this map (a .npz's 'version'), if it gave one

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
        r = _STENCIL
        rows = np.clip((i - 1)[..., None, None] + r[:, None], 0, self._rows_max)
        cols = np.clip((j - 1)[..., None, None] + r[None, :], 0, self._cols_max)
        return self.values[rows, cols]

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
