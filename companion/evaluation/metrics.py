"""Measures of a flight: the surveillance score (SPEC §1, eq. 1.2), its upper bound, tracking error.

Frames and units: positions are (north, east) in metres in the map plane of the local NED
frame; the sensor is a ``companion.sensor.Footprint`` (a number ``r`` means the thesis's disc
of radius ``r`` m); map values are uncertainty per square metre, so a raster cell holds
``value * cell_area`` of mass.

The surveillance score of one map (SPEC §1, choice): ``covered mass / total mass`` on a raster
over the map bounds with cells of at most a tenth of the footprint's swath (``r / 5`` for a
disc). The union of footprints counts an area once; a new map starts a new union
(``mission_scores``). The footprint's rim is anti-aliased (``Footprint.weights``), so the area
of one disc on the raster is within about 1 % of ``pi r^2``.

The baselines live in ``companion.evaluation.baselines``. Pure numpy, deterministic, no I/O.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from companion.evaluation.polyline import (_as_path, densify_polyline, path_headings, polyline_length,  # noqa: F401
                                           resample_polyline, split_altitude, truncate_polyline)
from companion.sensor import ArcClock, Footprint, PassLooks, PoseSensor, as_footprint, crossing_gap, looks_of

__all__ = [
    "CoverageRaster", "surveillance_score", "trajectory_score", "score_curve", "upper_bound", "mission_scores",
    "polyline_length", "resample_polyline", "densify_polyline", "truncate_polyline", "path_headings",
    "tracking_rmse", "tracking_max", "tracking_summary",
]

# Points x stencil cells stamped per chunk; bounds the temporaries of a long trajectory.
_STAMP_ELEMENTS = 1 << 20


# -- the coverage raster -----------------------------------------------------------------
class CoverageRaster:
    """A raster over ``bounds`` (default the map's) holding the map's mass per cell and the
    covered share of each cell (the union of the sensor footprints stamped so far, eq. 1.2).

    ``radius`` is the sensor: a ``Footprint``, or a number r for the disc of radius r (m);
    ``cell`` the largest allowed cell size (m), default and maximum a tenth of the footprint's
    swath (``r / 5`` for a disc, SPEC §1). The cells are chosen to tile the bounds exactly, so
    they are at most ``cell`` on a side. Cell centres sample the map (midpoint rule).

    Issue 15: with a ``PoseSensor`` (a camera, a range sensor) the covered share of a cell is
    its detection probability and the score is the expected detected mass: ``looks: passes``
    (default) the best look of each pass, passes compounded (``companion.sensor.looks``; the
    clock is the arc length stamped, ``reset`` restarts it), ``looks: best`` the best look of
    all; a path (``stamp_path``, ``score_curve``) is flown level at the sensor's altitude
    with the yaw along the path at ``speed`` m/s; ``stamp_poses`` stamps the poses flown.
    """

    def __init__(self, umap, radius: float | Footprint, cell: float | None = None, bounds=None, speed: float = 0.0):
        fp = as_footprint(radius)
        cmax = fp.swath / 10.0
        c = cmax if cell is None else float(cell)
        if not (np.isfinite(c) and 0 < c <= cmax * (1 + 1e-9)):
            raise ValueError(f"raster cell must be in (0, {cmax:g}] m (a tenth of the swath, r/5 for a disc), got {cell!r}")
        b = tuple(float(v) for v in (umap.bounds if bounds is None else bounds))
        if len(b) != 4 or not (b[0] < b[1] and b[2] < b[3]):
            raise ValueError(f"bounds must be (north_min, north_max, east_min, east_max), got {b}")
        self.sensor = fp  # the Footprint
        self.speed = float(speed)  # ground speed of a path (pose sensors)
        self.radius = fp.reach  # the farthest ground distance seen (m)
        self.bounds = b
        self.shape = (int(math.ceil((b[1] - b[0]) / c - 1e-9)), int(math.ceil((b[3] - b[2]) / c - 1e-9)))
        self.cell_north = (b[1] - b[0]) / self.shape[0]
        self.cell_east = (b[3] - b[2]) / self.shape[1]
        self.cell_area = self.cell_north * self.cell_east
        self._edge = math.sqrt(self.cell_area)  # width of the anti-aliased rim
        self.north = b[0] + self.cell_north * (np.arange(self.shape[0]) + 0.5)
        self.east = b[2] + self.cell_east * (np.arange(self.shape[1]) + 0.5)
        density = np.empty(self.shape)
        rows = max(1, (1 << 18) // self.shape[1])
        for i in range(0, self.shape[0], rows):
            nn, ee = np.meshgrid(self.north[i : i + rows], self.east, indexing="ij")
            density[i : i + rows] = umap.value(np.stack([nn, ee], axis=-1))
        if not np.all(np.isfinite(density)) or np.any(density < 0):
            raise ValueError("the map has NaN, infinite or negative values on the raster")
        self.density = density  # map value at the cell centres (per m^2)
        self.mass = density * self.cell_area  # mass per cell
        self.total_mass = float(self.mass.sum())
        if not self.total_mass > 0:
            raise ValueError("the map has zero mass over the raster")
        self.coverage = np.zeros(self.shape)  # covered share of each cell, in [0, 1]
        passes = looks_of(fp) == "passes"
        self.looks = PassLooks(self.coverage.size, crossing_gap(fp)) if passes else None
        self.clock = ArcClock()
        self._sorted_mass: np.ndarray | None = None
        half = fp.reach + self._edge
        self._win = (int(math.ceil(2 * half / self.cell_north)) + 2, int(math.ceil(2 * half / self.cell_east)) + 2)

    @property
    def sample_spacing(self) -> float:
        """Largest spacing (m) of samples along a path: half the smaller cell side."""
        return 0.5 * min(self.cell_north, self.cell_east)

    def reset(self) -> None:
        """Forget what was covered (a new map starts a new union, SPEC §1)."""
        self.coverage[:] = 0.0
        self.clock.reset()
        if self.looks is not None:
            self.looks.reset()

    def footprint(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Flat cell indices and covered shares of the footprints at ``points`` (M, 2) (unreduced)."""
        flat, dn, de, ok = self._window(_as_path(points), self._win)
        w = self.sensor.weights(dn, de, self._edge)
        mask = (w > 0) & ok
        return flat[mask], w[mask]

    def stamp_points(self, points) -> None:
        """Add the footprints seen from ``points`` (M, 2) to the covered union."""
        pts = _as_path(points)
        if len(pts) == 0:
            return
        step = max(1, _STAMP_ELEMENTS // (self._win[0] * self._win[1]))
        cov = self.coverage.reshape(-1)
        for k in range(0, len(pts), step):
            flat, w = self.footprint(pts[k : k + step])
            np.maximum.at(cov, flat, w)

    def stamp_poses(self, points, altitude_m, rpy, speed=0.0) -> None:
        """Issue 15: add the footprints of a ``PoseSensor`` seen from the poses flown: ground
        points (M, 2), altitudes (M,) m, roll/pitch/yaw (M, 3) rad, ground speeds (M,) m/s
        (scalars broadcast). A plain ``Footprint`` ignores the pose (``stamp_points``)."""
        pts = _as_path(points)
        if len(pts) == 0:
            return
        if not isinstance(self.sensor, PoseSensor):
            self.stamp_points(pts)
            return
        m = len(pts)
        h = np.broadcast_to(np.asarray(altitude_m, dtype=float), (m,))
        att = np.broadcast_to(np.asarray(rpy, dtype=float), (m, 3))
        v = np.broadcast_to(np.asarray(speed, dtype=float), (m,))
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(att)) and np.all(np.isfinite(v))):
            raise ValueError("poses must be finite (altitude, roll, pitch, yaw, speed)")
        cov = self.coverage.reshape(-1)
        arc = self.clock.times(pts)
        half = max(self.sensor.reach_at(h, att), self.radius) + self._edge
        win = (int(math.ceil(2 * half / self.cell_north)) + 2, int(math.ceil(2 * half / self.cell_east)) + 2)
        step = max(1, _STAMP_ELEMENTS // (win[0] * win[1]))
        for k in range(0, m, step):
            sl = slice(k, k + step)
            flat, dn, de, ok = self._window(pts[sl], win)
            w = self.sensor.weights_at(dn, de, self._edge, h[sl, None, None], att[sl, None, None, :], v[sl, None, None])
            mask = (w > 0) & ok
            if self.looks is None:
                np.maximum.at(cov, flat[mask], w[mask])
            else:  # passes: each pass's best look, passes compounded
                cells = self.looks.add(flat[mask], np.broadcast_to(arc[sl, None, None], mask.shape)[mask], w[mask])
                cov[cells] = self.looks.probability(cells)

    def _window(self, pts, win):
        """Flat cell indices, offsets (M, wn, 1), (M, 1, we) and validity of a ``win`` window
        around each point (M, 2)."""
        wn, we = win
        i0 = np.floor((pts[:, 0] - self.bounds[0]) / self.cell_north - 0.5 - wn / 2.0 + 1).astype(np.intp)
        j0 = np.floor((pts[:, 1] - self.bounds[2]) / self.cell_east - 0.5 - we / 2.0 + 1).astype(np.intp)
        ii = i0[:, None] + np.arange(wn)
        jj = j0[:, None] + np.arange(we)
        dn = (self.bounds[0] + self.cell_north * (ii + 0.5) - pts[:, :1])[:, :, None]
        de = (self.bounds[2] + self.cell_east * (jj + 0.5) - pts[:, 1:])[:, None, :]
        ok = ((ii >= 0) & (ii < self.shape[0]))[:, :, None] & ((jj >= 0) & (jj < self.shape[1]))[:, None, :]
        flat = ii[:, :, None] * self.shape[1] + jj[:, None, :]
        return flat, dn, de, ok

    def stamp_samples(self, points, headings, altitude_m=None) -> None:
        """Path samples (M, 2) with headings (M,) rad (a ``PoseSensor`` flies level at
        ``altitude_m`` (M,) m, default its own altitude, yaw along the path, at
        ``self.speed``; a plain footprint ignores them)."""
        if isinstance(self.sensor, PoseSensor):
            hd = np.asarray(headings, dtype=float)
            rpy = np.stack([np.zeros_like(hd), np.zeros_like(hd), hd], axis=-1)
            self.stamp_poses(points, self.sensor.altitude_m if altitude_m is None else altitude_m, rpy, self.speed)
        else:
            self.stamp_points(points)

    def stamp_path(self, path_xy) -> None:
        """Add the area swept by the footprint moving along the polyline ``path_xy`` (N, 2), or
        (N, 3) with the altitude flown (m) as its third column (issue 15: the footprint at each
        point's altitude)."""
        pts, _ = resample_polyline(path_xy, self.sample_spacing)
        xy, alt = split_altitude(pts)
        self.stamp_samples(xy, path_headings(xy), alt)

    def score_curve(self, path_xy, lengths, yaw: float | None = None) -> np.ndarray:
        """Stamp ``path_xy`` (on top of what is covered) and return the covered fraction after
        its first ``l`` metres for each ``l`` in ``lengths`` (see ``score_curve``); ``yaw``
        (rad) a constant heading flown instead of the yaw along the path (issue 15: today's
        follower without a yaw plan holds ``follower.yaw_deg``)."""
        return _curve_on(self, path_xy, lengths, yaw)

    def covered_mass(self) -> float:
        return float((self.coverage * self.mass).sum())

    def covered_fraction(self) -> float:
        """The surveillance score: covered mass / total mass, in [0, 1]."""
        return min(1.0, self.covered_mass() / self.total_mass)

    def covered_area(self) -> float:
        """Area (m^2) of the covered union, as seen by the raster."""
        return float(self.coverage.sum() * self.cell_area)

    def upper_bound(self, path_length) -> np.ndarray | float:
        """Most mass fraction a path of length ``l`` can cover: the footprint sweeps at most
        ``swath l + area`` m^2 (``2 r l + pi r^2`` for a disc), and the densest area of that size holds at most the sum of
        the heaviest cells up to that area (the last one in part). Scalar or array in."""
        if self._sorted_mass is None:
            self._sorted_mass = np.concatenate([[0.0], np.cumsum(np.sort(self.mass.reshape(-1))[::-1])])
        cum = self._sorted_mass
        l = np.maximum(np.asarray(path_length, dtype=float), 0.0)
        cells = (self.sensor.swath * l + self.sensor.area) / self.cell_area
        n = cum.size - 1
        k = np.minimum(np.floor(cells).astype(np.intp), n)
        frac = np.where(k < n, cells - k, 0.0)
        nxt = cum[np.minimum(k + 1, n)] - cum[k]
        out = np.where(cells >= n, 1.0, np.minimum(1.0, (cum[k] + frac * nxt) / cum[-1]))
        return float(out) if out.ndim == 0 else out


# -- scores --------------------------------------------------------------------------------
def surveillance_score(umap, points_xy, radius: float, cell: float | None = None) -> float:
    """SPEC §1 over waypoint discs: mass under the union of discs C(phi_n, r) / total mass."""
    (raster := CoverageRaster(umap, radius, cell)).stamp_points(points_xy)
    return raster.covered_fraction()


def trajectory_score(umap, trajectory_xy, radius: float, cell: float | None = None) -> float:
    """SPEC §1 over the flown trajectory: the sensor sees continuously, so the positions
    (N, 2) are joined by straight segments and sampled closer than half a cell."""
    (raster := CoverageRaster(umap, radius, cell)).stamp_path(trajectory_xy)
    return raster.covered_fraction()


def score_curve(umap, path_xy, radius: float, lengths, cell: float | None = None) -> np.ndarray:
    """Trajectory score of the first ``l`` metres of ``path_xy`` for each ``l`` in ``lengths``.

    Lengths beyond the path's own length give the score of the whole path. Non-decreasing in
    ``l`` by construction (the union only grows). Returns an array shaped like ``lengths``.
    """
    return CoverageRaster(umap, radius, cell).score_curve(path_xy, lengths)


def _curve_on(raster: CoverageRaster, path_xy, lengths, yaw: float | None = None) -> np.ndarray:
    """Stamp ``path_xy`` ((N, 2), or (N, 3) with the altitude) on ``raster`` in order of arc
    length, reading the score at ``lengths`` (horizontal metres); yaw along the path, or the
    constant ``yaw`` (rad)."""
    ls = np.asarray(lengths, dtype=float)
    flat = ls.reshape(-1)
    samples, s = resample_polyline(path_xy, raster.sample_spacing)
    pts, alt = split_altitude(samples)
    if yaw is not None and not math.isfinite(float(yaw)):
        raise ValueError(f"yaw must be finite (rad), got {yaw!r}")
    yaw = path_headings(pts) if yaw is None else np.full(len(pts), float(yaw))
    out = np.empty(flat.shape)
    done = 0  # samples stamped so far
    for idx in np.argsort(flat, kind="stable"):
        l = flat[idx]
        upto = int(np.searchsorted(s, l, side="right"))
        if upto > done:
            raster.stamp_samples(pts[done:upto], yaw[done:upto], None if alt is None else alt[done:upto])
            done = upto
        if done < len(pts) and done > 0 and s[done - 1] < l:  # the interpolated end point
            a = (l - s[done - 1]) / (s[done] - s[done - 1])
            end = samples[done - 1] + a * (samples[done] - samples[done - 1])
            raster.stamp_samples(end[None, :2], yaw[done - 1 : done], None if alt is None else end[2:])
        out[idx] = raster.covered_fraction()
    return out.reshape(ls.shape)


def upper_bound(umap, path_length, radius: float, cell: float | None = None):
    """The physical limit of the score for a path of length ``path_length`` m (scalar or
    array): the mass of the densest area ``2 r l + pi r^2`` over the total (see
    ``CoverageRaster.upper_bound``)."""
    return CoverageRaster(umap, radius, cell).upper_bound(path_length)


def mission_scores(segments: Iterable, radius: float, cell: float | None = None) -> list[float]:
    """Eq. 1.2 over a mission: ``segments`` yields ``(map, trajectory_xy)`` for each map in
    turn; each map's union starts empty. Returns the score of each map (the objective of
    eq. 1.2 in SPEC §1's fractional form is their sum)."""
    return [trajectory_score(umap, xy, radius, cell) for umap, xy in segments]


# -- tracking ------------------------------------------------------------------------------
def _error_norms(errors) -> np.ndarray:
    e = np.asarray(errors, dtype=float)
    if e.ndim == 0:
        e = e.reshape(1)
    norms = np.abs(e) if e.ndim == 1 else np.sqrt((e.reshape(e.shape[0], -1) ** 2).sum(axis=1))
    norms = norms[np.isfinite(norms)]
    if norms.size == 0:
        raise ValueError("no finite tracking errors")
    return norms


def tracking_rmse(errors) -> float:
    """Root mean square of tracking errors: (N,) signed scalars or (N, d) vectors (m)."""
    n = _error_norms(errors)
    return float(np.sqrt(np.mean(n * n)))


def tracking_max(errors) -> float:
    """Largest tracking error norm (m)."""
    return float(_error_norms(errors).max())


def tracking_summary(errors) -> dict:
    """RMSE, mean, 95th percentile and max of the error norms (m), and the sample count.

    Non-finite samples (e.g. before the first pose) are left out and counted."""
    e = np.asarray(errors, dtype=float)
    n = _error_norms(e)
    total = 1 if e.ndim == 0 else e.shape[0]
    return {
        "rmse": float(np.sqrt(np.mean(n * n))),
        "mean": float(n.mean()),
        "p95": float(np.percentile(n, 95)),
        "max": float(n.max()),
        "samples": int(n.size),
        "dropped": int(total - n.size),
    }
