"""Where new uncertainty maps come from in flight (the map source of DESIGN's diagram).

Two sources with one interface: ``poll() -> new map or None``, ``current`` (the last map
accepted), ``last_error`` (why the last candidate was refused, or None). Each reports a map
once per real change of content, never twice, never for a touch.

* ``FileMapSource``: watches a map file (any format of ``companion.maps.io``). The identity
  (device, inode, size, mtime_ns) and SHA-256 of the file are recorded at load, so an unchanged
  file, a touched file and a file refused before (remembered by digest, whatever the error)
  cost one ``stat`` (and one bounded read on a touch) and are never parsed again. Reads are
  bounded by ``MapLimits`` (regular files only, size, parse time, ...): ``poll()`` may take up
  to ``parse_timeout_s`` plus a read, so call it from a worker thread, never the control tick.
  Producers should write atomically (``companion map-publish``).
* ``SimulatedEstimator``: closes the loop of the thesis's Fig. 1.3 without a real estimator.
  Fed the flown positions, after each period it publishes a ``GridMap`` in which uncertainty
  under the flown sensor footprint has dropped (detection with probability ``p_detect``) and
  elsewhere relaxes back toward the prior; a period that changes nothing publishes nothing.
  Pure numerics; time enters as an argument.

Positions are (north, east) metres in the local NED frame; times are seconds of vehicle time.
A map from either source is accepted only if it passes ``check_map``.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from companion.errors import InputError, MapError
from companion.maps.checks import check_map
from companion.maps.grid import GridMap
from companion.maps.limits import MapLimits
from companion.maps.mixture import GaussianMixture
from companion.sensor import PassLooks, as_footprint, crossing_gap, footprint_at, looks_of, rpy_from_quaternion
from mavwire.safefile import file_identity, read_regular_file

__all__ = ["check_map", "MapSource", "FileMapSource", "EstimatorConfig", "SimulatedEstimator"]

_REMEMBERED_REFUSALS = 64
_SAME_MAP_RTOL = 1e-9  # an estimated map within this fraction of the peak everywhere is unchanged  # digests of refused contents kept (oldest forgotten first)


@runtime_checkable
class MapSource(Protocol):
    """What the mission needs of a map source (``FileMapSource``, ``SimulatedEstimator``).

    ``poll()`` returns a newly accepted map once per real change, else None; ``current`` is
    the last map accepted (None before the first); ``last_error`` why the last candidate was
    refused (None when the last one was accepted). A file source's ``poll`` reads files: call
    it from a worker thread, never on the control tick."""

    current: object
    last_error: str | None

    def poll(self): ...


class FileMapSource:
    """Report a map file's content once per real change.

    ``initial`` is the map flown at start: its ``file_stamp`` (set by ``load_map``) is taken
    as seen, so the file it was read from is not an update; an ``initial`` map without a stamp
    takes the file's current content as seen. ``loader(data, path, limits)`` parses the bytes
    read (default ``companion.maps.io.parse_map``, which also runs ``check_map``).

    Note: a ``.npy`` grid's bounds live in a YAML beside it, and a ``type: grid`` YAML's data in
    another file; only the named file is watched.
    """

    def __init__(self, path, loader=None, initial=None, limits: MapLimits | None = None):
        self.path = Path(path)
        self.limits = limits or MapLimits()
        if loader is None:
            from companion.maps.io import parse_map as loader
        self._parse = loader
        self.current = None if initial is None else check_map(initial, "initial map", self.limits)
        self.last_error: str | None = None
        self.reloads = 0  # maps accepted from the file
        self.refusals = 0  # candidates refused (each content once)
        self._identity_seen: tuple | str | None = None  # identity of the last file looked at
        self._digest_seen: str | None = None  # digest of the content of ``current``
        self._refused: OrderedDict[str, str] = OrderedDict()  # digest -> why
        if initial is not None:
            self._adopt_initial(initial)

    def _adopt_initial(self, initial) -> None:
        stamp = initial.file_stamp if isinstance(initial, (GridMap, GaussianMixture)) else None
        if stamp is None:
            try:
                _, stamp = read_regular_file(self.path, self.limits.max_file_bytes, str(self.path), MapError)
            except InputError:
                return  # nothing readable there yet: the first readable content is an update
        self._identity_seen, self._digest_seen = stamp.identity, stamp.sha256

    def _refuse(self, message: str) -> None:
        self.last_error = message
        self.refusals += 1

    def _remember_refused(self, digest: str, message: str) -> None:
        self._refused[digest] = message
        while len(self._refused) > _REMEMBERED_REFUSALS:
            self._refused.popitem(last=False)

    def poll(self):
        """A newly accepted map, or None (unchanged, or refused: see ``last_error``)."""
        try:
            ident = file_identity(self.path)
        except OSError as exc:
            if self._identity_seen != "missing":
                self._identity_seen = "missing"
                self._refuse(f"{self.path}: cannot read ({exc.strerror or exc}); keeping the previous map")
            return None
        if ident == self._identity_seen:
            return None
        self._identity_seen = ident  # this identity is dealt with below, whatever happens
        try:
            data, stamp = read_regular_file(self.path, self.limits.max_file_bytes, str(self.path), MapError)
        except InputError as exc:
            self._refuse(f"{exc}; keeping the previous map")
            return None
        self._identity_seen = stamp.identity
        digest = stamp.sha256
        if digest == self._digest_seen or digest in self._refused:
            return None  # a touch, a rewrite of the same bytes, or a content refused before
        try:
            candidate = check_map(self._parse(data, self.path, self.limits), str(self.path), self.limits)
        except Exception as exc:  # whatever the error (RecursionError, MemoryError, timeout, ...)
            message = f"{_one_line(exc, self.path)}; keeping the previous map"
            self._remember_refused(digest, message)
            self._refuse(message)
            return None
        if isinstance(candidate, (GridMap, GaussianMixture)):
            candidate.file_stamp = stamp
        self._digest_seen = digest
        self.current = candidate
        self.last_error = None
        self.reloads += 1
        return candidate


def _one_line(exc: BaseException, path=None) -> str:
    text = " ".join(str(exc).split())[:200]
    if not isinstance(exc, InputError):
        text = f"{path}: refused ({type(exc).__name__}{': ' + text if text else ''})"
    return text or type(exc).__name__


@dataclass(frozen=True)
class EstimatorConfig:
    """Settings of the simulated estimator (units in the names).

    ``period_s``: a new map is published every period of vehicle time.
    ``p_detect``: probability that the sensor resolves the uncertainty at a point under its
    footprint during one period (value *= 1 - p_detect there).
    ``regrow_time_s``: time constant of the relaxation back toward the prior
    (``v <- prior + (v - prior) exp(-dt / tau)``); ``inf`` never regrows.
    ``sensor_radius_m``: footprint radius r; ``edge_m``: width of the smooth rim of the
    footprint (the detection falls from full to none over it, centred on r).
    ``resolution_m``: grid cell of the published maps when the prior is not a grid.
    ``noise_std``: relative multiplicative noise on each published map (0: none)."""

    period_s: float = 2.0
    p_detect: float = 0.8
    regrow_time_s: float = 60.0
    sensor_radius_m: float = 1.0
    edge_m: float = 0.4
    resolution_m: float = 0.2
    noise_std: float = 0.0

    def __post_init__(self):
        checks = (
            ("period_s", self.period_s > 0),
            ("p_detect", 0.0 <= self.p_detect <= 1.0),
            ("regrow_time_s", self.regrow_time_s > 0),
            ("sensor_radius_m", self.sensor_radius_m > 0),
            ("edge_m", 0.0 <= self.edge_m < 2 * self.sensor_radius_m),
            ("resolution_m", self.resolution_m > 0),
            ("noise_std", 0.0 <= self.noise_std < 1.0),
        )
        for name, ok in checks:
            if not ok:
                raise InputError(f"estimator.{name}: out of range ({getattr(self, name)!r})")


def _smooth_disc(d: np.ndarray, r: float, edge: float) -> np.ndarray:
    """1 inside ``r - edge/2``, 0 outside ``r + edge/2``, smoothstep (C1) in between."""
    if edge <= 0:
        return (d <= r).astype(float)
    t = np.clip((r + 0.5 * edge - d) / edge, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class SimulatedEstimator:
    """Fig. 1.3's loop with a simple detection model (see ``EstimatorConfig``).

    The state is a grid over the prior's bounds (the prior's own grid if it is a
    ``GridMap``). ``observe(xy, t)`` records a flown position; when ``t`` has advanced a
    period past the last publication it publishes: the whole grid relaxes toward the prior
    over the elapsed time, then every cell under the footprint swept since the last
    publication (the union of the discs at the observed positions and along the segments
    between them, smooth at the rim) is multiplied by ``1 - p_detect * footprint``. The new
    map is returned by that ``observe`` call and by the next ``poll()``. A period whose map is
    the current one (to 1e-9 of its peak) publishes nothing (once per change, as the file source).

    Issue 15: with a ``sensor`` (a ``companion.sensor`` model: ``Camera``, ``RangeSensor``,
    ``Disc``) the footprint is the model's instead of the smooth disc, and its weights are the
    model's detection probabilities (a cell is multiplied by ``1 - p_detect * p``; set
    ``p_detect`` to 1 to use the model's probability alone); ``observe_pose`` observes with the
    footprint of the pose flown (altitude, attitude, speed), ``observe`` with the model's
    default pose (level at its altitude, yaw along the path). With the model's ``looks:
    passes`` (``companion.sensor.looks``) the looks add up as in the score: the best look
    within a pass, passes compounded, across publications too (a period multiplies a cell by
    ``1 - p_detect * d``, ``d`` the detection its looks added: ``1 - (1 - P) / (1 - P_before)``),
    so hovering is one look and the same flight detects the same wherever the periods fall.
    """

    def __init__(
        self,
        prior_map,
        config: EstimatorConfig | None = None,
        rng: np.random.Generator | None = None,
        t0: float = 0.0,
        sensor=None,
    ):
        self.config = config or EstimatorConfig()
        self.sensor = None if sensor is None else as_footprint(sensor)
        self._last_fp = self.sensor
        self.rng = rng if rng is not None else np.random.default_rng(0)
        check_map(prior_map, "prior map")
        if isinstance(prior_map, GridMap):
            grid = prior_map
        else:
            res = self.config.resolution_m
            b = prior_map.bounds
            if isinstance(prior_map, GaussianMixture):
                grid = prior_map.discretize(res)
            else:
                north = np.arange(b[0], b[1] + 1e-9, res)
                east = np.arange(b[2], b[3] + 1e-9, res)
                nn, ee = np.meshgrid(north, east, indexing="ij")
                grid = GridMap(prior_map.value(np.stack([nn, ee], -1)), (b[0], b[2]), res)
        self.prior = grid
        self._prior_values = grid.values.copy()
        self._values = grid.values.copy()
        self.north, self.east = grid.cell_centers()
        self.current: GridMap = grid
        self.last_error: str | None = None
        self.published = 0
        self._t_last = float(t0)
        self._pending_map: GridMap | None = None
        self._swept = np.zeros(grid.values.shape)  # footprint union since the last publication
        self._last_xy: dict = {}  # per track (a fleet member's id; 0 for one vehicle): its last position
        passes = self.sensor is not None and looks_of(self.sensor) == "passes"
        self._looks = PassLooks(grid.values.size, crossing_gap(self.sensor)) if passes else None
        self._arc = 0.0  # the passes' clock: the arc length swept (m)
        self._p_published = np.zeros(grid.values.size)  # the passes' P at the last publication

    # -- input -------------------------------------------------------------------------
    def observe(self, xy, t: float, track: int = 0):
        """Record the sensor at ``xy`` (north, east) at time ``t`` (s); returns the newly
        published map when this observation closes a period, else None. Non-finite input is
        refused (``last_error``) and changes nothing. ``track``: whose sensor (issue 18, one
        estimator for a fleet): the footprint is swept from that track's previous position."""
        p = np.asarray(xy, dtype=float).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or not math.isfinite(t):
            self.last_error = f"estimator: refused observation {xy!r} at t={t!r} (not a finite position and time)"
            return None
        self._sweep(p, self.sensor, track)
        if t - self._t_last >= self.config.period_s:
            return self._publish(t)
        return None

    def observe_pose(self, position_ned, attitude, speed: float, t: float):
        """``observe`` with the sensor model's footprint from the pose flown: ``position_ned``
        (3,), ``attitude`` (``[w, x, y, z]`` or roll, pitch, yaw rad), ground ``speed`` m/s
        (without a model: ``observe`` of the position). Non-finite input is refused."""
        pos = np.asarray(position_ned, dtype=float).reshape(-1)
        att = np.asarray(attitude, dtype=float).reshape(-1)
        ok = pos.shape == (3,) and att.size in (3, 4) and np.all(np.isfinite(pos)) and np.all(np.isfinite(att))
        if not (ok and math.isfinite(speed) and math.isfinite(t)) or (self.sensor is not None and pos[2] >= 0):
            self.last_error = f"estimator: refused pose {position_ned!r}, {attitude!r}, {speed!r} at t={t!r}"
            return None
        if self.sensor is None:
            return self.observe(pos[:2], t)
        rpy = rpy_from_quaternion(att) if att.size == 4 else att
        self._sweep(pos[:2].copy(), footprint_at(self.sensor, -pos[2], rpy, abs(speed)))
        if t - self._t_last >= self.config.period_s:
            return self._publish(t)
        return None

    def poll(self):
        """The map published since the last poll, or None."""
        m, self._pending_map = self._pending_map, None
        return m

    # -- numerics ------------------------------------------------------------------------
    def _sweep(self, p: np.ndarray, footprint=None, track: int = 0) -> None:
        """Add the footprint of the segment from ``track``'s previous position to ``p`` to the
        union (``footprint``: a sensor model's, else the smooth disc of the config)."""
        cfg = self.config
        a = self._last_xy.get(track, p)
        self._last_xy[track] = p
        self._last_fp = footprint
        reach = cfg.sensor_radius_m + 0.5 * cfg.edge_m if footprint is None else footprint.reach
        lo, hi = np.minimum(a, p) - reach, np.maximum(a, p) + reach
        i0, i1 = np.searchsorted(self.north, [lo[0], hi[0]])
        j0, j1 = np.searchsorted(self.east, [lo[1], hi[1]])
        if i0 >= i1 or j0 >= j1:
            return
        nn, ee = np.meshgrid(self.north[i0:i1], self.east[j0:j1], indexing="ij")
        ab = p - a
        if footprint is not None:
            w = np.asarray(footprint.swept(nn - a[0], ee - a[1], ab), dtype=float)
            if self._looks is not None:
                flat = np.arange(i0, i1)[:, None] * self._swept.shape[1] + np.arange(j0, j1)[None, :]
                length = math.hypot(*ab)
                cells = self._looks.add(flat, self._arc + 0.5 * length, np.clip(w, 0.0, 1.0))
                self._arc += length
                before = np.maximum(1.0 - self._p_published[cells], 1e-12)
                self._swept.reshape(-1)[cells] = np.clip(1.0 - (1.0 - self._looks.probability(cells)) / before, 0.0, 1.0)
                return
            block = self._swept[i0:i1, j0:j1]
            np.maximum(block, w, out=block)
            return
        L2 = float(ab @ ab)
        if L2 > 0:
            s = np.clip(((nn - a[0]) * ab[0] + (ee - a[1]) * ab[1]) / L2, 0.0, 1.0)
        else:
            s = np.zeros_like(nn)
        d = np.hypot(nn - (a[0] + s * ab[0]), ee - (a[1] + s * ab[1]))
        w = _smooth_disc(d, cfg.sensor_radius_m, cfg.edge_m)
        block = self._swept[i0:i1, j0:j1]
        np.maximum(block, w, out=block)

    def _publish(self, t: float):
        cfg = self.config
        dt = t - self._t_last
        keep = math.exp(-dt / cfg.regrow_time_s) if math.isfinite(cfg.regrow_time_s) else 1.0
        values = self._values.copy() if keep == 1.0 else self._prior_values + (self._values - self._prior_values) * keep
        values *= 1.0 - cfg.p_detect * self._swept
        if cfg.noise_std > 0:
            values = values * np.clip(1.0 + cfg.noise_std * self.rng.standard_normal(values.shape), 0.0, None)
        self._t_last = t
        self._swept[:] = 0.0
        if self._looks is not None:
            self._p_published = self._looks.probability()
        last, self._last_xy = self._last_xy, {}
        for track, xy in last.items():  # each track's current position starts the next period's sweep
            self._sweep(xy, self._last_fp, track)
        if not np.any(np.abs(values - self._values) > _SAME_MAP_RTOL * float(self._values.max())):
            return None  # nothing changed (nothing swept, regrowth below rounding): not an update
        try:
            new = check_map(GridMap(values, self.prior.origin, self.prior.resolution), "estimated map")
        except MapError as exc:
            self.last_error = f"{exc}; keeping the previous map"
            return None
        self._values = values
        self.current = new
        self.last_error = None
        self.published += 1
        self._pending_map = new
        return new
