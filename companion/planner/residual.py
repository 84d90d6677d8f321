"""Coverage mode: the residual map, the uncertainty the sensor has not covered yet.

Eq. 1.2 counts an area once per map. The ``coverage`` mode (SPEC §5 leaves it open; our
choice, issue 4) runs the waypoint state machine on ``h_res(x) = h(x) * (1 - c(x))``, ``c`` a
smooth coverage field in [0, 1]: 1 under what the sensor (a ``companion.sensor.Footprint``;
the disc of radius ``r``) has swept, 0 away from it, on a raster of cell ``s`` = half the
swath over the map bounds: a node is 1 when the footprint swept it along a covered segment
(``Footprint.swept``; for the disc ``c`` is about 1/2 at distance ``r`` and its integral
across a straight swath is ``2 r`` to within a cell), and ``c`` is the uniform cubic B-spline
blend of the 4x4 nodes around a point (C2: analytic bounded derivatives, smooth walls about
two cells wide). Marking and queries touch only nodes nearby; the raster is ``np.zeros``
(pages committed where written), so a 2000x2000-cell map costs nothing up front. Segments are
queued (``add_segment``) and become visible on ``commit()``, which the waypoint generator calls
when it restarts the optimizer (the surface being climbed must not change under it).
``ResidualMap`` implements the map interface, so ``HybridOptimizer`` and the fit run on it.

Issue 15 (nodes in steps of 1/255; a ``swept`` answering True/False marks 1): with a
sensor's ``looks: passes`` (``companion.sensor.looks``) a node holds the detection
probability ``P`` of its passes compounded, so ``h_res = h (1 - P)`` is the mass still
undetected (after a weak look it is not 0: a reason to come back); the plan's and the flown
footprints are separate layers (``LayeredLooks``). With ``looks: best`` (and the disc) a node
holds the best look as a share of the best the sensor can do (``peak``). ``sweep_pose`` marks
the footprint of the pose actually flown (``companion.sensor.footprint_at``).
"""

from __future__ import annotations

import math

import numpy as np

from companion.sensor import Footprint, LayeredLooks, as_footprint, crossing_gap, footprint_at, looks_of, rpy_from_quaternion

__all__ = ["CoverageField", "ResidualMap"]

_MAX_CELLS = 64_000_000  # the raster's cell is widened beyond this (uint8: 64 MB at most)
_BATCH_WINDOW = 16  # segments whose node window is at most this many nodes a side commit in one batch
_FULL = 255  # the raster's value of a node seen with probability 1


def _levels(seen) -> np.ndarray:
    """``Footprint.swept``'s answer (bool, or a probability in [0, 1]) as raster levels."""
    return np.rint(np.clip(np.asarray(seen, dtype=float), 0.0, 1.0) * _FULL).astype(np.uint8)


def _bspline_rows(t: np.ndarray):
    """Uniform cubic B-spline weights of the 4 nodes k-1..k+2 at fraction ``t`` and their
    first and second derivatives with respect to ``t``; each (..., 4)."""
    t2, t3 = t * t, t * t * t
    u = 1.0 - t
    w = np.stack([u * u * u, 3 * t3 - 6 * t2 + 4, -3 * t3 + 3 * t2 + 3 * t + 1, t3], axis=-1) / 6.0
    d = np.stack([-0.5 * u * u, 1.5 * t2 - 2 * t, -1.5 * t2 + t + 0.5, 0.5 * t2], axis=-1)
    s = np.stack([u, 3 * t - 2, 1 - 3 * t, t], axis=-1)
    return w, d, s


class CoverageField:
    """Smooth coverage ``c(x)`` in [0, 1] of the segments swept by the sensor ``sensor_radius``
    (a ``Footprint``, or a number r: the disc of radius r).

    ``bounds`` (north_min, north_max, east_min, east_max) is the area covered by the raster
    (plus a margin of the footprint's reach and 3 cells); queries outside it return the edge's
    (zero) coverage.
    """

    def __init__(self, bounds, sensor_radius: float | Footprint, cell: float | None = None):
        if isinstance(sensor_radius, (int, float)) and not sensor_radius > 0:
            raise ValueError(f"sensor radius must be positive, got {sensor_radius}")
        self.footprint = as_footprint(sensor_radius)
        r = self.footprint.reach
        g = np.linspace(-r, r, 81)
        peak = float(np.max(self.footprint.weights(g[:, None], g[None, :], g[1] - g[0])))
        self.peak = peak if peak > 0 else 1.0  # the best detection probability of one look
        passes = looks_of(self.footprint) == "passes"
        self._scale = 1.0 if passes else self.peak  # a node's level: P (passes), else a share of peak
        self.radius = r
        s = float(cell) if cell is not None else 0.5 * self.footprint.swath
        n_min, n_max, e_min, e_max = (float(b) for b in bounds)
        while True:
            margin = int(math.ceil(r / s)) + 3
            n0 = int(math.ceil((n_max - n_min) / s)) + 1 + 2 * margin
            n1 = int(math.ceil((e_max - e_min) / s)) + 1 + 2 * margin
            if n0 * n1 <= _MAX_CELLS:
                break
            s *= 1.5
        self.cell = s
        self.origin = np.array([n_min - margin * s, e_min - margin * s])
        self.shape = (n0, n1)
        self.raster = np.zeros(self.shape, dtype=np.uint8)
        self.looks = LayeredLooks(n0 * n1, crossing_gap(self.footprint)) if passes else None
        self._pending: list[tuple[np.ndarray, np.ndarray]] = []
        self._pending_posed: list[tuple[np.ndarray, np.ndarray, Footprint]] = []
        self.segments_committed = 0

    # -- building ------------------------------------------------------------------------------
    def add_segment(self, p, q) -> None:
        """Queue the capsule of radius ``r`` around the segment p-q (visible after ``commit``)."""
        self._pending.append((np.asarray(p, dtype=float).reshape(2), np.asarray(q, dtype=float).reshape(2)))

    def sweep_observation(self, previous, position):
        """The sensor was at ``position`` after ``previous`` (None at first): queue the segment
        between them once it is half a cell long; returns the new previous position (NaN
        positions are ignored)."""
        p = np.asarray(position, dtype=float).reshape(2)
        if not np.all(np.isfinite(p)):
            return previous
        if previous is None:
            self.add_segment(p, p)
            return p
        if math.hypot(*(p - previous)) >= 0.5 * self.cell:
            self.add_segment(previous, p)
            return p
        return previous

    def sweep_pose(self, previous, position_ned, attitude, speed: float, sensor):
        """``sweep_observation`` with the footprint of the pose flown (issue 15): ``sensor`` (a
        ``PoseSensor`` or a plain ``Footprint``) seen from ``position_ned`` (3,) (altitude
        ``-down``) at ``attitude`` (a quaternion ``[w, x, y, z]`` or roll, pitch, yaw rad) and
        ground ``speed`` (m/s). Non-finite poses and poses on or below the ground are ignored."""
        pos = np.asarray(position_ned, dtype=float).reshape(3)
        att = np.asarray(attitude, dtype=float).reshape(-1)
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(att)) and math.isfinite(speed)) or pos[2] >= 0:
            return previous
        rpy = rpy_from_quaternion(att) if att.size == 4 else att.reshape(3)
        fp = footprint_at(sensor, -pos[2], rpy, abs(speed))
        p = pos[:2].copy()
        if previous is None or math.hypot(*(p - previous)) >= 0.5 * self.cell:
            self._pending_posed.append((p if previous is None else previous, p, fp))
            return p
        return previous

    @property
    def pending(self) -> int:
        return len(self._pending) + len(self._pending_posed)

    def commit(self) -> None:
        """Rasterize the queued segments: the nodes the footprint swept become covered (short
        segments in one batch, long ones one by one; the same nodes either way)."""
        for p, q, fp in self._pending_posed:
            self._mark(p, q, fp, LayeredLooks.FLOWN)
        self.segments_committed += len(self._pending_posed)
        self._pending_posed.clear()
        if self.looks is not None:  # passes: in order, segment by segment
            for p, q in self._pending:
                self._mark(p, q)
            self.segments_committed += len(self._pending)
            self._pending.clear()
        if not self._pending:
            return
        P = np.array([p for p, _ in self._pending])
        Q = np.array([q for _, q in self._pending])
        s, r = self.cell, self.radius
        lo = np.maximum(np.floor((np.minimum(P, Q) - r - self.origin) / s).astype(int), 0)
        hi = np.minimum(np.ceil((np.maximum(P, Q) + r - self.origin) / s).astype(int), np.array(self.shape) - 1)
        size = hi - lo + 1
        batch = np.all(size >= 1, axis=1) & np.all(size <= _BATCH_WINDOW, axis=1)
        for k in np.nonzero(~batch)[0]:
            self._mark(P[k], Q[k])
        if np.any(batch):
            self._mark_batch(P[batch], Q[batch], lo[batch], hi[batch])
        self.segments_committed += len(self._pending)
        self._pending.clear()

    def _mark_batch(self, P, Q, lo, hi) -> None:
        """``_mark`` for many short segments at once (a window of nodes per segment)."""
        w0, w1 = int((hi[:, 0] - lo[:, 0]).max()) + 1, int((hi[:, 1] - lo[:, 1]).max()) + 1
        ki = lo[:, 0, None] + np.arange(w0)  # (S, w0)
        kj = lo[:, 1, None] + np.arange(w1)  # (S, w1)
        window = (ki <= hi[:, 0, None])[:, :, None] & (kj <= hi[:, 1, None])[:, None, :]
        ni = self.origin[0] + self.cell * ki
        ej = self.origin[1] + self.cell * kj
        dn = ni[:, :, None] - P[:, 0, None, None]
        de = ej[:, None, :] - P[:, 1, None, None]
        level = _levels(self.footprint.swept(dn, de, (Q - P)[:, None, None, :]) / self._scale) * window
        inside = level > 0
        ii = np.broadcast_to(ki[:, :, None], inside.shape)[inside]
        jj = np.broadcast_to(kj[:, None, :], inside.shape)[inside]
        np.maximum.at(self.raster, (ii, jj), level[inside])

    def _mark(self, p: np.ndarray, q: np.ndarray, footprint: Footprint | None = None, layer: int = 0) -> None:
        fp = self.footprint if footprint is None else footprint
        s, r = self.cell, fp.reach
        lo = np.floor((np.minimum(p, q) - r - self.origin) / s).astype(int)
        hi = np.ceil((np.maximum(p, q) + r - self.origin) / s).astype(int)
        lo = np.maximum(lo, 0)
        hi = np.minimum(hi, np.array(self.shape) - 1)
        if np.any(hi < lo):
            return
        ni = self.origin[0] + s * np.arange(lo[0], hi[0] + 1)
        ej = self.origin[1] + s * np.arange(lo[1], hi[1] + 1)
        seen = np.asarray(fp.swept(ni[:, None] - p[0], ej[None, :] - p[1], q - p), dtype=float) / self._scale
        if self.looks is not None:
            flat = np.arange(lo[0], hi[0] + 1)[:, None] * self.shape[1] + np.arange(lo[1], hi[1] + 1)[None, :]
            cells, P = self.looks.look(layer, flat, np.clip(seen, 0.0, 1.0), math.hypot(*(q - p)))
            self.raster.reshape(-1)[cells] = _levels(P)
            return
        view = self.raster[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1]
        np.maximum(view, _levels(seen), out=view)

    def carry_from(self, other: "CoverageField", changed=None) -> None:
        """Issue 12 item 3 (eq. 1.2's union across the flight): what ``other`` (a field of an
        earlier map; its queued segments are committed first) saw stays seen here, projected onto this raster (nearest node),
        except at nodes where ``changed(points (..., 2)) -> bool array`` is true (the map
        changed there). Same raster geometry and no ``changed``: the raster is taken over."""
        other.commit()  # a new map restarts the optimizer: what was flown becomes visible
        same = other.shape == self.shape and other.cell == self.cell and np.array_equal(other.origin, self.origin)
        if same and changed is None:
            self.raster = other.raster
            self.looks = other.looks if self.looks is not None and other.looks is not None else self._seeded()
            return
        if same:
            src = other.raster.copy()
        else:
            k = np.rint((self.origin[0] + self.cell * np.arange(self.shape[0]) - other.origin[0]) / other.cell)
            m = np.rint((self.origin[1] + self.cell * np.arange(self.shape[1]) - other.origin[1]) / other.cell)
            ok_k = (k >= 0) & (k < other.shape[0])
            ok_m = (m >= 0) & (m < other.shape[1])
            kk = np.clip(k, 0, other.shape[0] - 1).astype(np.intp)
            mm = np.clip(m, 0, other.shape[1] - 1).astype(np.intp)
            src = other.raster[kk[:, None], mm[None, :]] * (ok_k[:, None] & ok_m[None, :]).astype(np.uint8)
        if changed is not None:
            i, j = np.nonzero(src)
            if i.size:
                pts = np.stack([self.origin[0] + self.cell * i, self.origin[1] + self.cell * j], axis=-1)
                drop = np.asarray(changed(pts), dtype=bool).reshape(i.shape)
                src[i[drop], j[drop]] = 0
        np.maximum(self.raster, src, out=self.raster)
        self.looks = self._seeded()

    def _seeded(self) -> LayeredLooks | None:
        """Passes: the raster's probabilities as finished passes (a map carried over)."""
        if self.looks is not None:
            self.looks.seed(self.raster.reshape(-1) * (1.0 / _FULL))
        return self.looks

    # -- queries -------------------------------------------------------------------------------
    def _locate(self, pts: np.ndarray):
        u = (pts[..., 0] - self.origin[0]) / self.cell
        v = (pts[..., 1] - self.origin[1]) / self.cell
        u = np.clip(u, 1.0, self.shape[0] - 3.0)
        v = np.clip(v, 1.0, self.shape[1] - 3.0)
        k = np.minimum(np.floor(u).astype(np.intp), self.shape[0] - 4 + 1)
        m = np.minimum(np.floor(v).astype(np.intp), self.shape[1] - 4 + 1)
        return k, m, u - k, v - m

    def _patches(self, k, m) -> np.ndarray:
        r = np.arange(-1, 3)
        return self.raster[(k[..., None, None] + r[:, None]), (m[..., None, None] + r[None, :])] * (1.0 / _FULL)

    def evaluate(self, xy, derivatives: int = 0):
        """``c`` at points ``xy`` (..., 2); with ``derivatives`` 1 also the gradient (..., 2),
        with 2 also the Hessian (..., 2, 2)."""
        pts = np.asarray(xy, dtype=float)
        k, m, t, u = self._locate(pts)
        P = self._patches(k, m)  # (..., 4, 4)
        wn, dn, sn = _bspline_rows(t)
        we, de, se = _bspline_rows(u)
        Pwe = np.einsum("...ij,...j->...i", P, we)
        c = np.einsum("...i,...i->...", wn, Pwe)
        if derivatives == 0:
            return c
        s = self.cell
        Pde = np.einsum("...ij,...j->...i", P, de)
        grad = np.stack([np.einsum("...i,...i->...", dn, Pwe), np.einsum("...i,...i->...", wn, Pde)], -1) / s
        if derivatives == 1:
            return c, grad
        Pse = np.einsum("...ij,...j->...i", P, se)
        cnn = np.einsum("...i,...i->...", sn, Pwe)
        cne = np.einsum("...i,...i->...", dn, Pde)
        cee = np.einsum("...i,...i->...", wn, Pse)
        H = np.stack([np.stack([cnn, cne], -1), np.stack([cne, cee], -1)], -2) / (s * s)
        return c, grad, H

    def _scalar_patch(self, x):
        """The 4x4 nodes around one point as nested lists, and its fractions; None if all 0."""
        u = (float(x[0]) - self.origin[0]) / self.cell
        v = (float(x[1]) - self.origin[1]) / self.cell
        u = min(max(u, 1.0), self.shape[0] - 3.0)
        v = min(max(v, 1.0), self.shape[1] - 3.0)
        k, m = min(int(u), self.shape[0] - 3), min(int(v), self.shape[1] - 3)
        patch = self.raster[k - 1 : k + 3, m - 1 : m + 3]
        if not patch.any():
            return None
        return (patch * (1.0 / _FULL)).tolist(), u - k, v - m

    @staticmethod
    def _rows(t: float):
        """``_bspline_rows`` for one fraction, in plain floats (no numpy overhead)."""
        t2, t3, u = t * t, t * t * t, 1.0 - t
        return ((u * u * u / 6.0, (3 * t3 - 6 * t2 + 4) / 6.0, (-3 * t3 + 3 * t2 + 3 * t + 1) / 6.0, t3 / 6.0),
                (-0.5 * u * u, 1.5 * t2 - 2 * t, -1.5 * t2 + t + 0.5, 0.5 * t2), (u, 3 * t - 2, 1 - 3 * t, t))

    def value_at(self, x) -> float:
        """Fast single-point ``c(x)``."""
        q = self._scalar_patch(x)
        if q is None:
            return 0.0
        P, t, u = q
        wn, we = self._rows(t)[0], self._rows(u)[0]
        return sum(wn[i] * sum(P[i][j] * we[j] for j in range(4)) for i in range(4))

    def point(self, x) -> tuple[float, np.ndarray, np.ndarray] | None:
        """Fast single-point query: ``(c, grad, Hessian)`` at ``x`` (2,), or None where the
        4x4 nodes around ``x`` are all uncovered (c = 0 with zero derivatives)."""
        q = self._scalar_patch(x)
        if q is None:
            return None
        P, t, u = q
        wn, dn, sn = self._rows(t)
        we, de, se = self._rows(u)
        Pwe = [sum(P[i][j] * we[j] for j in range(4)) for i in range(4)]
        Pde = [sum(P[i][j] * de[j] for j in range(4)) for i in range(4)]
        Pse = [sum(P[i][j] * se[j] for j in range(4)) for i in range(4)]
        s = self.cell
        c = sum(wn[i] * Pwe[i] for i in range(4))
        gn = sum(dn[i] * Pwe[i] for i in range(4)) / s
        ge = sum(wn[i] * Pde[i] for i in range(4)) / s
        hnn = sum(sn[i] * Pwe[i] for i in range(4)) / (s * s)
        hne = sum(dn[i] * Pde[i] for i in range(4)) / (s * s)
        hee = sum(wn[i] * Pse[i] for i in range(4)) / (s * s)
        return c, np.array([gn, ge]), np.array([[hnn, hne], [hne, hee]])


class ResidualMap:
    """``h_res = h (1 - c)``: the map ``base`` with the coverage ``field`` removed.

    Implements the map interface with the product rule on the base map's own value,
    gradient, second differences and Hessian and the field's analytic derivatives, so where
    nothing is covered it returns exactly the base map's numbers.
    """

    def __init__(self, base, field: CoverageField):
        self.base = base
        self.field = field
        self.bounds = base.bounds
        if hasattr(base, "resolution"):
            self.resolution = base.resolution  # the fit window and supervisor use the grid cell
        self._memo: tuple[tuple[float, float], float, np.ndarray] | None = None

    def _base_hg(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """The base map's value and gradient at one point, memoized for the last point asked
        (the supervisor and the optimizer query the same iterate one after the other)."""
        key = (float(x[0]), float(x[1]))
        if self._memo is None or self._memo[0] != key:
            self._memo = (key, float(self.base.value(x)), np.asarray(self.base.gradient(x), dtype=float))
        return self._memo[1], self._memo[2].copy()

    def __repr__(self) -> str:
        return f"ResidualMap({self.base!r}, cell={self.field.cell})"

    def value(self, xy) -> np.ndarray:
        pts = np.asarray(xy, dtype=float)
        if pts.shape == (2,):
            return self.base.value(pts) * (1.0 - self.field.value_at(pts))
        return self.base.value(pts) * (1.0 - self.field.evaluate(pts))

    def gradient(self, xy) -> np.ndarray:
        pts = np.asarray(xy, dtype=float)
        if pts.shape == (2,):
            q = self.field.point(pts)
            if q is None:
                return self.base.gradient(pts)
            h, g = self._base_hg(pts)
            c, gc, _ = q
            return g * (1.0 - c) - h * gc
        c, gc = self.field.evaluate(pts, 1)
        return self.base.gradient(pts) * (1.0 - c)[..., None] - self.base.value(pts)[..., None] * gc

    def second_differences(self, xy, dx: float | None = None) -> np.ndarray:
        """Per-axis second differences of ``h_res`` (product rule on the base's differences)."""
        pts = np.asarray(xy, dtype=float)
        sd = self.base.second_differences(pts, dx)
        if pts.shape == (2,):
            q = self.field.point(pts)
            if q is None:
                return sd
            c, gc, Hc = q
            h, g = self._base_hg(pts)
            return sd * (1.0 - c) - 2.0 * g * gc - h * np.diag(Hc)
        c, gc, Hc = self.field.evaluate(pts, 2)
        h, g = self.base.value(pts), self.base.gradient(pts)
        diag = np.stack([Hc[..., 0, 0], Hc[..., 1, 1]], -1)
        return sd * (1.0 - c)[..., None] - 2.0 * g * gc - h[..., None] * diag

    def hessian(self, xy) -> np.ndarray:
        pts = np.asarray(xy, dtype=float)
        c, gc, Hc = self.field.evaluate(pts, 2)
        h, g, H = self.base.value(pts), self.base.gradient(pts), self.base.hessian(pts)
        outer = g[..., :, None] * gc[..., None, :]
        return H * (1.0 - c)[..., None, None] - outer - np.swapaxes(outer, -1, -2) - h[..., None, None] * Hc

    def value_gradient_hessian(self, x) -> tuple[float, np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float).reshape(2)
        h, g, H = self.base.value_gradient_hessian(x)
        q = self.field.point(x)
        if q is None:
            return float(h), g, H
        c, gc, Hc = q
        outer = np.outer(g, gc)
        return float(h * (1.0 - c)), g * (1.0 - c) - h * gc, H * (1.0 - c) - outer - outer.T - h * Hc
