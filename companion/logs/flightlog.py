"""Flight log folder: per-tick records (``ticks.npz``), events, waypoints, raw ``flight.tlog``.

``FlightLog`` is written by the mission (the imperative shell) and read back by
``companion report``. Per-tick records go into preallocated numpy columns that double when
full, so a tick costs one row write and no allocation. Files in the folder:

* ``ticks.npz``     one array per column of ``TICK_COLUMNS`` (vehicle time first);
* ``waypoints.csv`` north, east, down, state, vehicle time the waypoint was handed over;
* ``events.json``   phases, failsafes and link problems, in order, with vehicle and wall time;
* ``flight.tlog``   every MAVLink frame in and out (``mavlink_io.tlog.TlogWriter``);
* ``map.npz``       the map(s) flown over, as rasters (for the report's figures and scores);
* ``meta.json``     the configuration and versions the flight ran with.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TICK_COLUMNS", "STATE_CODES", "FlightLog", "read_flight_log", "FlightRecord"]

# name -> width (number of floats)
TICK_COLUMNS: dict[str, int] = {
    "t": 1,  # vehicle time of the pose, s
    "position": 3,  # NED m
    "velocity": 3,  # NED m/s
    "q": 4,  # measured attitude, w x y z
    "target_position": 3,  # p_d(gamma), NED m
    "target_velocity": 3,
    "position_error": 1,  # ||p - p_d||, m
    "gamma": 1,
    "gamma_max": 1,
    "planner_state": 1,  # STATE_CODES
    "u_des": 3,  # m/s^2 NED
    "rpy": 3,  # commanded roll, pitch, yaw (rad)
    "thrust": 1,  # commanded normalized thrust
    "hover_thrust": 1,  # estimate in use
    "tick_us": 1,  # compute time of the control tick (pose in -> setpoint out), microseconds
    "latency_us": 1,  # pose frame received -> setpoint sent, microseconds (wall clock)
    "sent_wall_s": 1,  # time.monotonic() right after the setpoint was sent (0 when not streaming)
    "surveying": 1,  # 1 while the survey phase runs, 0 during climb / transit
    "streaming": 1,  # 1 when this pose was answered with a setpoint (the columns above are set)
    "airborne": 1,  # 1 while armed and not on the ground
}
STATE_CODES = {"NONE": 0, "GLOBAL": 1, "LOCAL": 2, "SPIRAL_FIT": 3, "SPIRAL": 4, "FIXED": 5, "START": 6, "TRANSIT": 7}


def _jsonable(obj: Any) -> Any:
    if is_dataclass(obj):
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
    """Writes one flight's log folder ``directory`` (created if missing)."""

    def __init__(self, directory: str | Path, capacity: int = 8192):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self._cols = {k: np.zeros((capacity, w)) for k, w in TICK_COLUMNS.items()}
        self._n = 0
        self.events: list[dict[str, Any]] = []
        self.waypoints: list[tuple[float, float, float, str, float]] = []
        self.maps: list[tuple[float, Any]] = []

    def __len__(self) -> int:
        return self._n

    def tick(self, **values) -> None:
        """Record one control tick; missing columns stay 0, unknown names are an error."""
        if self._n == next(iter(self._cols.values())).shape[0]:
            for k, arr in self._cols.items():
                self._cols[k] = np.concatenate([arr, np.zeros_like(arr)])
        row = self._n
        cols = self._cols
        for k, v in values.items():
            cols[k][row] = v  # KeyError on a typo: a bug, not input
        self._n += 1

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

    def columns(self) -> dict[str, np.ndarray]:
        """The recorded ticks so far (views), one array per column."""
        out = {}
        for k, arr in self._cols.items():
            view = arr[: self._n]
            out[k] = view[:, 0] if TICK_COLUMNS[k] == 1 else view
        return out

    def save(self, meta: dict | None = None) -> None:
        """Write ticks, waypoints, events, maps and meta into the folder."""
        np.savez_compressed(self.dir / "ticks.npz", **self.columns())
        with open(self.dir / "waypoints.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["north", "east", "down", "state", "t"])
            w.writerows(self.waypoints)
        (self.dir / "events.json").write_text(json.dumps(self.events, indent=1))
        if self.maps:
            arrays = {}
            for n, (t, umap) in enumerate(self.maps):
                grid = umap if hasattr(umap, "values") else umap.discretize(_map_resolution(umap))
                arrays[f"values_{n}"] = grid.values
                arrays[f"bounds_{n}"] = np.array(grid.bounds)
                arrays[f"t_{n}"] = np.array(t)
                if hasattr(umap, "means"):
                    arrays[f"means_{n}"] = umap.means
            np.savez_compressed(self.dir / "map.npz", count=np.array(len(self.maps)), **arrays)
        if meta is not None:
            (self.dir / "meta.json").write_text(json.dumps(_jsonable(meta), indent=1))


def _map_resolution(umap) -> float:
    b = umap.bounds
    return max(b[1] - b[0], b[3] - b[2]) / 400.0


class FlightRecord:
    """A flight log folder read back: ``ticks`` columns, ``waypoints``, ``events``, ``maps``."""

    def __init__(self, directory: Path, ticks, waypoints, events, maps, meta):
        self.dir = directory
        self.ticks = ticks
        self.waypoints = waypoints
        self.events = events
        self.maps = maps  # list of (t, GridMap, means or None)
        self.meta = meta


def read_flight_log(directory: str | Path) -> FlightRecord:
    """Read a folder written by ``FlightLog.save``; raises ``InputError`` when it is not one."""
    from companion.errors import InputError
    from companion.maps import GridMap

    d = Path(directory)
    path = d / "ticks.npz"
    if not path.is_file():
        raise InputError(f"{d}: not a flight log folder (no ticks.npz)")
    try:
        with np.load(path, allow_pickle=False) as z:
            ticks = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(f"{path}: unreadable ({exc})") from exc
    missing = [k for k in TICK_COLUMNS if k not in ticks]
    if missing:
        raise InputError(f"{path}: missing column {missing[0]!r}")
    waypoints = []
    if (d / "waypoints.csv").is_file():
        with open(d / "waypoints.csv", newline="") as f:
            for row in csv.DictReader(f):
                waypoints.append((float(row["north"]), float(row["east"]), float(row["down"]), row["state"], float(row["t"])))
    events = json.loads((d / "events.json").read_text()) if (d / "events.json").is_file() else []
    maps = []
    if (d / "map.npz").is_file():
        with np.load(d / "map.npz", allow_pickle=False) as z:
            for n in range(int(z["count"])):
                b = z[f"bounds_{n}"]
                v = z[f"values_{n}"]
                res = (b[1] - b[0]) / (v.shape[0] - 1)
                means = z[f"means_{n}"] if f"means_{n}" in z.files else None
                maps.append((float(z[f"t_{n}"]), GridMap(v, (b[0], b[2]), res), means))
    meta = json.loads((d / "meta.json").read_text()) if (d / "meta.json").is_file() else {}
    return FlightRecord(d, ticks, waypoints, events, maps, meta)
