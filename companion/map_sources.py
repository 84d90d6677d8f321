"""Where new uncertainty maps come from in flight (the map source of DESIGN's diagram).

Two sources with one interface: ``poll() -> new map or None``, ``current`` (the last map
accepted), ``last_error`` (why the last candidate was refused, or None).

* ``FileMapSource``: watches a map file (any format of ``companion.map_io``) and reloads it
  when it changes. Producers should write atomically (write a temporary file, then rename);
  a partially written or invalid file is refused with the reason kept in ``last_error``, and
  the previous map stays current. This is the only class here that touches the file system.
* ``SimulatedEstimator``: closes the loop of the thesis's Fig. 1.3 without a real estimator.
  Fed the flown positions, after each period it publishes a ``GridMap`` in which uncertainty
  under the flown sensor footprint has dropped (detection with probability ``p_detect``) and
  elsewhere relaxes back toward the prior. Pure numerics; time enters as an argument.

Positions are (north, east) metres in the local NED frame; times are seconds of vehicle time.
A map from either source is accepted only if it passes ``check_map`` (a bad map is refused and
the previous one kept).
"""

from __future__ import annotations

import hashlib
import math
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.errors import InputError, MapError
from companion.maps import GaussianMixture, GridMap

__all__ = ["check_map", "FileMapSource", "EstimatorConfig", "SimulatedEstimator"]

# What loading a bad file may raise besides MapError (which map_io raises for every case it knows).
_LOAD_ERRORS = (InputError, OSError, ValueError, TypeError, KeyError, IndexError, EOFError, zipfile.BadZipFile)


def check_map(candidate, what: str = "map"):
    """Return ``candidate`` if it is a usable map, else raise ``MapError`` naming the problem.

    A ``GridMap`` or ``GaussianMixture`` validated its values on construction; any other
    object must offer ``value``, ``gradient`` and finite ``bounds``, and its value at the
    centre of its bounds must be finite and >= 0."""
    if isinstance(candidate, (GridMap, GaussianMixture)):
        return candidate
    for attr in ("value", "gradient", "bounds"):
        if not hasattr(candidate, attr):
            raise MapError(f"{what}: not a map (no {attr!r})")
    b = np.asarray(candidate.bounds, dtype=float).reshape(-1)
    if b.shape != (4,) or not np.all(np.isfinite(b)) or not (b[0] < b[1] and b[2] < b[3]):
        raise MapError(f"{what}: bad bounds {candidate.bounds!r}")
    v = float(np.asarray(candidate.value(np.array([(b[0] + b[1]) / 2, (b[2] + b[3]) / 2]))))
    if not (math.isfinite(v) and v >= 0):
        raise MapError(f"{what}: value {v} at the centre of its bounds")
    return candidate


class FileMapSource:
    """Reload a map file when it changes.

    ``poll()`` compares the file's identity (inode, mtime, size) with the last one seen and,
    if it changed, its SHA-256 with the last content seen: an unchanged file costs one
    ``stat`` and is never parsed again. Changed content is parsed with ``loader`` (default
    ``companion.map_io.load_map``) and read again afterwards; a file that changed while it
    was being read is left for the next poll. A refused file (partial, invalid, missing)
    sets ``last_error`` and keeps ``current``; the same bad content is not parsed again.

    Note: a ``.npy`` grid's bounds live in a YAML beside it, which is not watched; give
    ``.npz`` or ``.csv`` grids (bounds inside) or YAML maps to a file source.
    """

    def __init__(self, path, loader=None, initial=None):
        self.path = Path(path)
        if loader is None:
            from companion.map_io import load_map as loader
        self._load = loader
        self.current = None if initial is None else check_map(initial, "initial map")
        self.last_error: str | None = None
        self.reloads = 0  # maps accepted from the file
        self.refusals = 0  # candidates refused
        self._stat_seen: tuple | None = None
        self._hash_seen: str | None = None

    def _digest(self) -> str:
        return hashlib.sha256(self.path.read_bytes()).hexdigest()

    def _read_same(self, digest: str) -> bool:
        try:
            return self._digest() == digest
        except OSError:
            return False

    def _refuse(self, message: str) -> None:
        self.last_error = message
        self.refusals += 1

    def poll(self):
        """A newly accepted map, or None (unchanged, or refused: see ``last_error``)."""
        try:
            st = os.stat(self.path)
        except OSError as exc:
            if self._stat_seen != "missing":
                self._stat_seen = "missing"
                self._refuse(f"{self.path}: cannot read ({exc.strerror or exc}); keeping the previous map")
            return None
        ident = (st.st_ino, st.st_mtime_ns, st.st_size)
        if ident == self._stat_seen:
            return None
        try:
            before = self._digest()
        except OSError as exc:
            self._refuse(f"{self.path}: cannot read ({exc.strerror or exc}); keeping the previous map")
            return None
        if before == self._hash_seen:
            self._stat_seen = ident
            return None
        try:
            candidate = check_map(self._load(self.path), str(self.path))
        except _LOAD_ERRORS as exc:
            # the file may still be changing: remember it as bad only if it reads the same twice
            if self._read_same(before):
                self._stat_seen, self._hash_seen = ident, before
            self._refuse(f"{_one_line(exc)}; keeping the previous map")
            return None
        if not self._read_same(before):
            self._refuse(f"{self.path}: changed while being read; will read it again")
            return None
        self._stat_seen, self._hash_seen = ident, before
        self.current = candidate
        self.last_error = None
        self.reloads += 1
        return candidate


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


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
    map is returned by that ``observe`` call and by the next ``poll()``.
    """

    def __init__(
        self,
        prior_map,
        config: EstimatorConfig | None = None,
        rng: np.random.Generator | None = None,
        t0: float = 0.0,
    ):
        self.config = config or EstimatorConfig()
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
        self._last_xy: np.ndarray | None = None

    # -- input -------------------------------------------------------------------------
    def observe(self, xy, t: float):
        """Record the sensor at ``xy`` (north, east) at time ``t`` (s); returns the newly
        published map when this observation closes a period, else None. Non-finite input is
        refused (``last_error``) and changes nothing."""
        p = np.asarray(xy, dtype=float).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or not math.isfinite(t):
            self.last_error = f"estimator: refused observation {xy!r} at t={t!r} (not a finite position and time)"
            return None
        self._sweep(p)
        if t - self._t_last >= self.config.period_s:
            return self._publish(t)
        return None

    def poll(self):
        """The map published since the last poll, or None."""
        m, self._pending_map = self._pending_map, None
        return m

    # -- numerics ------------------------------------------------------------------------
    def _sweep(self, p: np.ndarray) -> None:
        """Add the footprint of the segment from the previous position to ``p`` to the union."""
        cfg = self.config
        a = p if self._last_xy is None else self._last_xy
        self._last_xy = p
        reach = cfg.sensor_radius_m + 0.5 * cfg.edge_m
        lo, hi = np.minimum(a, p) - reach, np.maximum(a, p) + reach
        i0, i1 = np.searchsorted(self.north, [lo[0], hi[0]])
        j0, j1 = np.searchsorted(self.east, [lo[1], hi[1]])
        if i0 >= i1 or j0 >= j1:
            return
        nn, ee = np.meshgrid(self.north[i0:i1], self.east[j0:j1], indexing="ij")
        ab = p - a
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
        values = self._prior_values + (self._values - self._prior_values) * keep
        values *= 1.0 - cfg.p_detect * self._swept
        if cfg.noise_std > 0:
            values = values * np.clip(1.0 + cfg.noise_std * self.rng.standard_normal(values.shape), 0.0, None)
        self._t_last = t
        self._swept[:] = 0.0
        if self._last_xy is not None:  # the current position starts the next period's sweep
            last, self._last_xy = self._last_xy, None
            self._sweep(last)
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
