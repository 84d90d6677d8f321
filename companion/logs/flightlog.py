"""Flight log folder writer: per-tick records streamed to disk in fixed chunks, events, maps.

``FlightLog`` is written by the mission (the imperative shell) and read back by
``companion report`` (``companion.logs.record.read_flight_log``). Ticks are written into a
preallocated chunk of ``chunk_ticks`` rows (``RowChunks``); a full chunk is appended to a spool
file in the folder by a writer thread and its buffer reused, so memory stays flat however long
the flight and the control tick never waits for the disk. ``save`` turns the spool into
``ticks.npz``. A write failure (disk full, folder removed, permission) stops the tick log, is
recorded once as a ``log_error`` event and in ``log_errors``, and never raises into the
control loop. Files:

* ``ticks.npz``     one array per column of ``TICK_COLUMNS`` (vehicle time first);
* ``waypoints.csv`` north, east, down, state, vehicle time the waypoint was handed over;
* ``events.json``   phases, failsafes and link problems, in order, with vehicle and wall time;
* ``flight.tlog``   every MAVLink frame in and out (``mavlink_io.tlog.TlogWriter``);
* ``map.npz``       the map(s) flown over, as rasters (for the report's figures and scores);
* ``meta.json``     the configuration and versions the flight ran with, and ``log_errors``.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import time
import zipfile
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from companion.errors import InputError
from companion.logs.chunks import RowChunks
from companion.logs.columns import ROW_WIDTH, STATE_CODES, TICK_COLUMNS, column_slices
from companion.logs.logdir import check_log_dir
from companion.logs.record import FlightRecord, read_flight_log
from companion.maps.grid import GridMap
from companion.maps.mixture import GaussianMixture

__all__ = ["TICK_COLUMNS", "STATE_CODES", "FlightLog", "check_log_dir", "read_flight_log", "FlightRecord", "SPOOL_NAME", "map_raster"]

SPOOL_NAME = "ticks.spool"
MAPS_SPOOL = "maps.spool"  # one .npz per map used, gathered into map.npz by save()  # raw float64 rows of ROW_WIDTH, removed once ticks.npz is written


def jsonable(obj: Any) -> Any:
    if is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(asdict(obj))
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


class FlightLog:
    """Writes one flight's log folder ``directory`` (created if missing).

    ``tick(**fields)`` records one control tick (names from ``TICK_COLUMNS``; missing ones are
    0, an unknown one is a ``ValueError`` at once); ``tick_row(row)`` the same from a whole row. ``spool_path`` overrides where full chunks
    go (tests point it at ``/dev/full``).
    """

    def __init__(self, directory: str | Path, chunk_ticks: int = 4096, spool_path: str | Path | None = None):
        self.dir = Path(directory)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            self._spool_path = Path(spool_path) if spool_path is not None else self.dir / SPOOL_NAME
            self._spool = open(self._spool_path, "wb", buffering=0)
        except OSError as exc:
            raise InputError(f"--log-dir {self.dir}: cannot create the flight log ({exc.strerror or exc})") from exc
        self._rows = RowChunks(chunk_ticks, self._write_rows, "flightlog-writer")
        self._stopped = False  # the tick log failed: ticks are no longer recorded
        self._saved = False
        self._dropped = 0  # ticks not recorded (control thread)
        self.log_errors: list[str] = []
        self.events: list[dict[str, Any]] = []
        self.waypoints: list[tuple[float, float, float, str, float]] = []
        self.maps: list[tuple[float, Path]] = []  # (from vehicle time, spooled raster)
        self._maps_saved = False

    @property
    def dropped_ticks(self) -> int:
        """Ticks that are not in the log because writing it failed."""
        return self._dropped + self._rows.lost

    def __len__(self) -> int:
        return len(self._rows)

    def tick(self, **values) -> None:
        """Record one control tick; missing columns stay 0, an unknown name is a ValueError."""
        if self._stopped or self._rows.failure is not None:
            self._drop(values.get("t"))
            return
        if not self._rows.put(values):
            self._dropped += self._rows.chunk_ticks
            self._stop(f"tick log writer to {self._spool_path} fell behind (disk too slow); "
                       "ticks are no longer recorded, the flight goes on", values.get("t"))

    def tick_row(self, row) -> None:
        """Record one control tick given as a whole row (``ROW_WIDTH`` numbers in
        ``TICK_COLUMNS`` order, vehicle time first): what ``tick`` does, in one step."""
        if self._stopped or self._rows.failure is not None:
            self._drop(row[0])
            return
        if not self._rows.put_row(row):
            self._dropped += self._rows.chunk_ticks
            self._stop(f"tick log writer to {self._spool_path} fell behind (disk too slow); "
                       "ticks are no longer recorded, the flight goes on", row[0])

    def _drop(self, t) -> None:
        self._dropped += 1
        if not self._stopped:  # the writer failed: say so once, from the control thread
            self._stop(self._failure_message(), t)

    def _failure_message(self) -> str:
        return (f"tick log write to {self._spool_path} failed ({self._rows.failure}); "
                "ticks are no longer recorded, the flight goes on")

    def _write_rows(self, rows: np.ndarray) -> None:
        """Writer thread: append rows to the spool file."""
        data = memoryview(rows).cast("B")
        while data:
            data = data[self._spool.write(data) :]

    def _stop(self, message: str, vehicle_time_s) -> None:
        self._stopped = True
        self.log_errors.append(message)
        self.event("log_error", message, None if vehicle_time_s is None else float(vehicle_time_s))

    def close(self) -> None:
        """Write what is pending, end the writer thread and close the spool file (idempotent)."""
        self._rows.close()
        if self._rows.failure is not None and not self._stopped:
            self._stop(self._failure_message(), None)
        try:
            self._spool.close()
        except OSError:
            pass

    def event(self, kind: str, message: str, vehicle_time_s: float | None = None, **extra) -> dict:
        """Record a phase change, failsafe or link problem; returns the record."""
        rec = {"kind": kind, "message": message, "t": vehicle_time_s, "wall_time": time.time(), **jsonable(extra)}
        self.events.append(rec)
        return rec

    def waypoint(self, ned, state: str, vehicle_time_s: float) -> None:
        self.waypoints.append((float(ned[0]), float(ned[1]), float(ned[2]), state, float(vehicle_time_s)))

    def map_used(self, vehicle_time_s: float, umap) -> None:
        """Remember a map flown over (from ``vehicle_time_s`` on) for the report."""
        # Rasterized and spooled to disk by the writer thread: the log keeps no map in memory
        # (a simulated estimator publishing a 1001^2 grid every few seconds would otherwise grow
        # it by gigabytes an hour); only (time, spool file) stays here.
        n = len(self.maps)
        spooled = self.dir / MAPS_SPOOL / f"map_{n:05d}.npz"
        self.maps.append((float(vehicle_time_s), spooled))
        self._rows.submit(lambda: self._spool_map(spooled, umap))

    def _spool_map(self, path: Path, umap) -> None:
        """Writer thread: one map as a raster (plus the mixture's means) in the spool folder."""
        try:
            path.parent.mkdir(exist_ok=True)
            grid = map_raster(umap)
            extra = {"means": umap.means} if hasattr(umap, "means") else {}
            np.savez(path, values=grid.values, bounds=np.array(grid.bounds), **extra)
        except OSError as exc:
            self.log_errors.append(f"{path}: map not spooled ({exc.strerror or exc})")

    def _all_rows(self) -> np.ndarray:
        """Every recorded row so far (the spool read back, then the current chunk)."""
        if self._saved:
            with np.load(self.dir / "ticks.npz") as z:
                return np.concatenate([z[k].reshape(len(z["t"]), -1) for k in TICK_COLUMNS], axis=1)
        self._rows.join()  # the chunks handed over are on disk
        current = self._rows.chunk[: self._rows.row]
        if not self._rows.consumed:
            return current.copy()
        spooled = np.fromfile(self._spool_path, dtype=np.float64, count=self._rows.consumed * ROW_WIDTH)
        return np.concatenate([spooled.reshape(-1, ROW_WIDTH), current])

    def columns(self) -> dict[str, np.ndarray]:
        """The recorded ticks so far (copies), one array per column."""
        rows = self._all_rows()
        return {k: rows[:, s] for k, s in column_slices().items()}

    def save(self, meta: dict | None = None) -> list[str]:
        """Write ticks, waypoints, events, maps and meta into the folder; returns ``log_errors``.

        Never raises on a write failure: each failed file is one entry of ``log_errors``
        (also written into ``meta.json`` when that still can be).
        """
        self.close()
        self._write("ticks.npz", self._save_ticks)  # what was recorded, even after a failure
        self._write("waypoints.csv", self._save_waypoints)
        self._write("map.npz", self._save_maps)
        self._write("events.json", lambda p: p.write_text(json.dumps(jsonable(self.events), indent=1)))
        if meta is not None:
            full = {**meta, "log_errors": list(self.log_errors)}
            self._write("meta.json", lambda p: p.write_text(json.dumps(jsonable(full), indent=1)))
        return list(self.log_errors)

    def _write(self, name: str, write) -> None:
        try:
            write(self.dir / name)
        except OSError as exc:
            self.log_errors.append(f"{self.dir / name}: not written ({exc.strerror or exc})")

    def _save_ticks(self, path: Path) -> None:
        if self._saved:  # saved once already: the spool is gone, ticks.npz stands
            return
        n = self._rows.consumed
        if n:
            rows = np.memmap(self._spool_path, dtype=np.float64, mode="r", shape=(n, ROW_WIDTH))
        else:
            rows = np.zeros((0, ROW_WIDTH))
        np.savez_compressed(path, **{k: np.ascontiguousarray(rows[:, s]) for k, s in column_slices().items()})
        del rows
        if self._spool_path.parent == self.dir:
            os.unlink(self._spool_path)
        self._stopped = True  # saved: later ticks are not part of this log
        self._saved = True

    def _save_waypoints(self, path: Path) -> None:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["north", "east", "down", "state", "t"])
            w.writerows(self.waypoints)

    def _save_maps(self, path: Path) -> None:
        """``map.npz`` (``count``, ``values_n``, ``bounds_n``, ``t_n``, ``means_n``) written one
        spooled map at a time, so saving needs no more memory than the largest map."""
        if not self.maps or self._maps_saved:  # saved once already: the spool is gone
            return
        self._maps_saved = True
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            def put(name: str, arr) -> None:
                with zf.open(name + ".npy", "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(arr), allow_pickle=False)

            put("count", np.array(len(self.maps)))
            for n, (t, spooled) in enumerate(self.maps):
                if not spooled.is_file():  # its spooling failed (reported in log_errors)
                    continue
                with np.load(spooled) as z:
                    put(f"values_{n}", z["values"])
                    put(f"bounds_{n}", z["bounds"])
                    put(f"t_{n}", np.array(t))
                    if "means" in z.files:
                        put(f"means_{n}", z["means"])
        shutil.rmtree(self.dir / MAPS_SPOOL, ignore_errors=True)


def map_raster(umap):
    """The map as a ``GridMap``: itself when it is one, else sampled 400 cells across
    (``discretize``; a mixture of axis-aligned Gaussians as ``mixture_raster``)."""
    if hasattr(umap, "values"):
        return umap
    b = umap.bounds
    res = max(b[1] - b[0], b[3] - b[2]) / 400.0
    if isinstance(umap, GaussianMixture) and not np.any(umap.covariances[:, 0, 1]):
        return mixture_raster(umap, res)
    return umap.discretize(res)


def mixture_raster(umap: GaussianMixture, resolution: float) -> GridMap:
    """Eq. 2.26 on the grid of ``umap.discretize(resolution)`` for axis-aligned covariances:
    each term ``c_k exp(-dn^2/2s_n^2) exp(-de^2/2s_e^2)`` is an outer product, so the raster is
    one matrix product (north x K)(K x east) instead of K exponentials per cell (a 1000-term
    map: 4.5 s of the log's thread to ~0.05 s; equal to ``discretize`` to rounding)."""
    b = umap.bounds
    n_north = int(np.floor((b[1] - b[0]) / resolution + 1e-9)) + 1
    n_east = int(np.floor((b[3] - b[2]) / resolution + 1e-9)) + 1
    north = b[0] + resolution * np.arange(n_north)
    east = b[2] + resolution * np.arange(n_east)
    cov, mu = umap.covariances, umap.means
    coef = umap.weights / (2.0 * np.pi * np.sqrt(cov[:, 0, 0] * cov[:, 1, 1]))
    a = np.exp(-0.5 * (north[:, None] - mu[None, :, 0]) ** 2 / cov[None, :, 0, 0])
    e = np.exp(-0.5 * (east[:, None] - mu[None, :, 1]) ** 2 / cov[None, :, 1, 1])
    grid = GridMap((a * coef) @ e.T, (b[0], b[2]), resolution)
    grid.source = umap  # as discretize: the oracle of a sampled mixture is the mixture's
    return grid
