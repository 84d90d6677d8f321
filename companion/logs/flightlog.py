"""Flight log folder writer: per-tick records streamed to disk in fixed chunks, events, maps.

``FlightLog`` is written by the mission (the imperative shell) and read back by
``companion report`` (``companion.logs.record.read_flight_log``). Ticks are written into one
preallocated chunk of ``chunk_ticks`` rows; a full chunk is appended to a spool file in the
folder and the same buffer is reused, so memory stays flat however long the flight. A write
failure (disk full, folder removed, permission) stops the tick log, is recorded once as a
``log_error`` event and in ``log_errors``, and never raises into the control loop. Files:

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
import queue
import threading
import time
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

from companion.errors import InputError
from companion.logs.columns import ROW_WIDTH, STATE_CODES, TICK_COLUMNS, column_slices
from companion.logs.logdir import check_log_dir
from companion.logs.record import FlightRecord, read_flight_log

__all__ = ["TICK_COLUMNS", "STATE_CODES", "FlightLog", "check_log_dir", "read_flight_log", "FlightRecord", "SPOOL_NAME"]

SPOOL_NAME = "ticks.spool"  # raw float64 rows of ROW_WIDTH, removed once ticks.npz is written
SPARE_CHUNKS = 2  # zeroed buffers made at the start, beside the one in use
MAX_PENDING_BYTES = 32 * 1024 * 1024  # the writer may fall this far behind before ticks are dropped


def _jsonable(obj: Any) -> Any:
    if is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(asdict(obj))
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


class FlightLog:
    """Writes one flight's log folder ``directory`` (created if missing).

    ``tick(**fields)`` records one control tick (names from ``TICK_COLUMNS``; missing ones are
    0, an unknown one is a ``ValueError`` at once). ``spool_path`` overrides where full chunks
    go (tests point it at ``/dev/full``).
    """

    def __init__(self, directory: str | Path, chunk_ticks: int = 4096, spool_path: str | Path | None = None):
        if chunk_ticks < 1:
            raise ValueError(f"chunk_ticks must be >= 1, got {chunk_ticks}")
        self.dir = Path(directory)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            self._spool_path = Path(spool_path) if spool_path is not None else self.dir / SPOOL_NAME
            self._spool = open(self._spool_path, "wb", buffering=0)
        except OSError as exc:
            raise InputError(f"--log-dir {self.dir}: cannot create the flight log ({exc.strerror or exc})") from exc
        self._chunk_ticks = chunk_ticks
        self._buffers = 1 + SPARE_CHUNKS
        self._free: queue.SimpleQueue = queue.SimpleQueue()  # zeroed buffers ready for use
        for _ in range(SPARE_CHUNKS):
            self._free.put(np.full((chunk_ticks, ROW_WIDTH), 0.0))  # pages touched now, not in flight
        self._chunk = np.full((chunk_ticks, ROW_WIDTH), 0.0)
        self._full: queue.Queue = queue.Queue()  # (buffer, rows) for the writer thread; None ends it
        self._writer = threading.Thread(target=self._write_chunks, name="flightlog-writer", daemon=True)
        self._writer.start()
        self._slices = column_slices()
        self._row = 0
        self._handed = 0  # rows handed to the writer
        self._spooled = 0  # rows the writer has written
        self._write_failure: str | None = None  # set by the writer thread, reported by tick()
        self._stopped = False  # the tick log failed: ticks are no longer recorded
        self._saved = False
        self._dropped = 0  # ticks not recorded (control thread)
        self._lost = 0  # rows not written (writer thread)
        self.log_errors: list[str] = []
        self.events: list[dict[str, Any]] = []
        self.waypoints: list[tuple[float, float, float, str, float]] = []
        self.maps: list[tuple[float, Any]] = []

    @property
    def dropped_ticks(self) -> int:
        """Ticks that are not in the log because writing it failed."""
        return self._dropped + self._lost

    def __len__(self) -> int:
        return self._handed + self._row

    def tick(self, **values) -> None:
        """Record one control tick; missing columns stay 0, an unknown name is a ValueError."""
        if self._stopped or self._write_failure is not None:
            self._dropped(values.get("t"))
            return
        row = self._chunk[self._row]
        slices = self._slices
        try:
            for k, v in values.items():
                row[slices[k]] = v
        except KeyError as exc:
            row[:] = 0.0
            raise ValueError(f"FlightLog.tick: unknown field {exc.args[0]!r} (known: {', '.join(TICK_COLUMNS)})") from None
        self._row += 1
        if self._row == self._chunk_ticks:
            self._hand_over()

    def _dropped(self, t) -> None:
        self._dropped += 1
        if not self._stopped:  # the writer failed: say so once, from the control thread
            self._stop(self._write_failure or "tick log failed", None if t is None else float(t))

    def _hand_over(self) -> None:
        """Give the full chunk to the writer thread and continue in a spare zeroed buffer."""
        try:
            spare = self._free.get_nowait()
        except queue.Empty:  # the writer is behind: a new buffer, within the budget
            if (self._buffers + 1) * self._chunk.nbytes > max(MAX_PENDING_BYTES, 4 * self._chunk.nbytes):
                self._dropped += self._row
                self._stop(f"tick log writer to {self._spool_path} fell {self._buffers - 1} chunks behind "
                           "(disk too slow); ticks are no longer recorded, the flight goes on",
                           float(self._chunk[self._row - 1, 0]))
                return
            spare = np.full(self._chunk.shape, 0.0)
            self._buffers += 1
        self._full.put((self._chunk, self._row))
        self._handed += self._row
        self._chunk = spare
        self._row = 0

    def _write_chunks(self) -> None:
        """Writer thread: append full chunks to the spool file, recycle the buffers."""
        while True:
            item = self._full.get()
            try:
                if item is None:
                    return
                buf, rows = item
                if self._write_failure is None:
                    try:
                        data = memoryview(buf[:rows]).cast("B")
                        while data:
                            data = data[self._spool.write(data) :]
                        self._spooled += rows
                    except (OSError, ValueError) as exc:  # ValueError: the file was closed
                        self._lost += rows
                        self._write_failure = (
                            f"tick log write to {self._spool_path} failed ({getattr(exc, 'strerror', None) or exc}); "
                            "ticks are no longer recorded, the flight goes on"
                        )
                else:
                    self._lost += rows
                buf.fill(0.0)
                self._free.put(buf)
            finally:
                self._full.task_done()

    def _stop(self, message: str, vehicle_time_s: float | None) -> None:
        self._stopped = True
        self._row = 0
        self.log_errors.append(message)
        self.event("log_error", message, vehicle_time_s)

    def close(self) -> None:
        """Write what is pending, end the writer thread and close the spool file (idempotent)."""
        if self._writer.is_alive():
            if not self._stopped and self._row:
                self._hand_over()
            self._full.put(None)
            self._writer.join()
        if self._write_failure is not None and not self._stopped:
            self._stop(self._write_failure, None)
        try:
            self._spool.close()
        except OSError:
            pass

    def event(self, kind: str, message: str, vehicle_time_s: float | None = None, **extra) -> dict:
        """Record a phase change, failsafe or link problem; returns the record."""
        rec = {"kind": kind, "message": message, "t": vehicle_time_s, "wall_time": time.time(), **_jsonable(extra)}
        self.events.append(rec)
        return rec

    def waypoint(self, ned, state: str, vehicle_time_s: float) -> None:
        self.waypoints.append((float(ned[0]), float(ned[1]), float(ned[2]), state, float(vehicle_time_s)))

    def map_used(self, vehicle_time_s: float, umap) -> None:
        """Remember a map flown over (from ``vehicle_time_s`` on) for the report."""
        self.maps.append((float(vehicle_time_s), umap))

    def _rows(self) -> np.ndarray:
        """Every recorded row so far (the spool read back, then the current chunk)."""
        if self._saved:
            with np.load(self.dir / "ticks.npz") as z:
                return np.concatenate([z[k].reshape(len(z["t"]), -1) for k in TICK_COLUMNS], axis=1)
        self._full.join()  # the chunks handed over are on disk
        current = self._chunk[: self._row]
        if not self._spooled:
            return current.copy()
        spooled = np.fromfile(self._spool_path, dtype=np.float64, count=self._spooled * ROW_WIDTH)
        return np.concatenate([spooled.reshape(-1, ROW_WIDTH), current])

    def columns(self) -> dict[str, np.ndarray]:
        """The recorded ticks so far (copies), one array per column."""
        rows = self._rows()
        return {k: rows[:, s] for k, s in self._slices.items()}

    def save(self, meta: dict | None = None) -> list[str]:
        """Write ticks, waypoints, events, maps and meta into the folder; returns ``log_errors``.

        Never raises on a write failure: each failed file is one entry of ``log_errors``
        (also written into ``meta.json`` when that still can be).
        """
        self.close()
        self._write("ticks.npz", self._save_ticks)  # what was recorded, even after a failure
        self._write("waypoints.csv", self._save_waypoints)
        self._write("map.npz", self._save_maps)
        self._write("events.json", lambda p: p.write_text(json.dumps(_jsonable(self.events), indent=1)))
        if meta is not None:
            full = {**meta, "log_errors": list(self.log_errors)}
            self._write("meta.json", lambda p: p.write_text(json.dumps(_jsonable(full), indent=1)))
        return list(self.log_errors)

    def _write(self, name: str, write) -> None:
        try:
            write(self.dir / name)
        except OSError as exc:
            self.log_errors.append(f"{self.dir / name}: not written ({exc.strerror or exc})")

    def _save_ticks(self, path: Path) -> None:
        n = self._spooled
        if n:
            rows = np.memmap(self._spool_path, dtype=np.float64, mode="r", shape=(n, ROW_WIDTH))
        else:
            rows = np.zeros((0, ROW_WIDTH))
        np.savez_compressed(path, **{k: np.ascontiguousarray(rows[:, s]) for k, s in self._slices.items()})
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
        if not self.maps:
            return
        arrays = {}
        for n, (t, umap) in enumerate(self.maps):
            grid = umap if hasattr(umap, "values") else umap.discretize(_map_resolution(umap))
            arrays[f"values_{n}"] = grid.values
            arrays[f"bounds_{n}"] = np.array(grid.bounds)
            arrays[f"t_{n}"] = np.array(t)
            if hasattr(umap, "means"):
                arrays[f"means_{n}"] = umap.means
        np.savez_compressed(path, count=np.array(len(self.maps)), **arrays)


def _map_resolution(umap) -> float:
    b = umap.bounds
    return max(b[1] - b[0], b[3] - b[2]) / 400.0
