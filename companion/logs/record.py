"""Reading a flight log folder back, refusing a damaged one with one clear line.

Ticks come from ``ticks.npz``, or, when that is missing, from the MCAP log ``flight.mcap``
(``companion.logs.mcap_read``). Every problem (missing or truncated files, bad JSON, columns of
the wrong shape) is an ``InputError`` that names the file.
"""

from __future__ import annotations

import csv
import json
import zipfile
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.logs.columns import TICK_COLUMNS

__all__ = ["FlightRecord", "read_flight_log", "read_ticks_npz"]

_DAMAGED = (ValueError, OSError, EOFError, KeyError, IndexError, TypeError, zipfile.BadZipFile)
OPTIONAL_COLUMNS = ("sent_wall_s",)  # added later: older logs do not have it


class FlightRecord:
    """A flight log folder read back: ``ticks`` columns, ``waypoints``, ``events``, ``maps``."""

    def __init__(self, directory: Path, ticks, waypoints, events, maps, meta):
        self.dir = directory
        self.ticks = ticks
        self.waypoints = waypoints
        self.events = events
        self.maps = maps  # list of (t, GridMap, means or None)
        self.meta = meta


def check_ticks(ticks: dict, source: Path) -> dict:
    """Every column present, numeric, finite-shaped and of one length; returns float arrays."""
    n = None
    out = {}
    for k, width in TICK_COLUMNS.items():
        if k not in ticks:
            if k in OPTIONAL_COLUMNS and n is not None:
                out[k] = np.zeros(n)
                continue
            raise InputError(f"{source}: missing column {k!r}")
        a = np.asarray(ticks[k])
        if a.dtype.kind not in "fiu":
            raise InputError(f"{source}: column {k!r} is not numeric ({a.dtype})")
        want = (a.shape[0],) if width == 1 else (a.shape[0] if a.ndim else 0, width)
        if a.ndim == 0 or a.shape != want:
            raise InputError(f"{source}: column {k!r} has shape {a.shape}, expected (n,{'' if width == 1 else f' {width}'})")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise InputError(f"{source}: column {k!r} has {a.shape[0]} rows, 't' has {n}")
        out[k] = a.astype(np.float64, copy=False)
    return out


def read_ticks_npz(path: Path) -> dict:
    try:
        with np.load(path, allow_pickle=False) as z:
            ticks = {k: z[k] for k in z.files}
    except _DAMAGED as exc:
        raise InputError(f"{path}: unreadable, damaged or truncated ({type(exc).__name__}: {exc})") from None
    return check_ticks(ticks, path)


def _read_json(path: Path, kind: type, default):
    if not path.is_file():
        return default
    try:
        value = json.loads(path.read_text())
    except (ValueError, OSError, RecursionError) as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(value, kind):
        raise InputError(f"{path}: expected a JSON {kind.__name__}, got {type(value).__name__}")
    return value


def _read_waypoints(path: Path) -> list:
    if not path.is_file():
        return []
    out = []
    try:
        with open(path, newline="") as f:
            for n, row in enumerate(csv.DictReader(f), start=2):
                try:
                    out.append((float(row["north"]), float(row["east"]), float(row["down"]), str(row["state"]), float(row["t"])))
                except (KeyError, TypeError, ValueError) as exc:
                    raise InputError(f"{path}: line {n} is not a waypoint ({exc})") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: unreadable ({exc})") from None
    return out


def _read_maps(path: Path) -> list:
    from companion.maps import GridMap

    if not path.is_file():
        return []
    maps = []
    try:
        with np.load(path, allow_pickle=False) as z:
            for n in range(int(z["count"])):
                b = np.asarray(z[f"bounds_{n}"], dtype=float)
                v = z[f"values_{n}"]
                if v.ndim != 2 or v.shape[0] < 2 or b.shape != (4,):
                    raise InputError(f"{path}: map {n} has values of shape {v.shape} and bounds of shape {b.shape}")
                res = (b[1] - b[0]) / (v.shape[0] - 1)
                means = z[f"means_{n}"] if f"means_{n}" in z.files else None
                maps.append((float(z[f"t_{n}"]), GridMap(v, (b[0], b[2]), res), means))
    except InputError:
        raise
    except _DAMAGED as exc:
        raise InputError(f"{path}: unreadable, damaged or truncated ({type(exc).__name__}: {exc})") from None
    return maps


def read_flight_log(directory: str | Path) -> FlightRecord:
    """Read a folder written by ``FlightLog.save``; raises ``InputError`` when it is not one."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"{d}: not a flight log folder (no such folder)")
    path = d / "ticks.npz"
    if path.is_file():
        ticks = read_ticks_npz(path)
    elif (d / "flight.mcap").is_file():
        from companion.logs.mcap_read import read_mcap_ticks

        ticks = check_ticks(read_mcap_ticks(d / "flight.mcap"), d / "flight.mcap")
    else:
        raise InputError(f"{d}: not a flight log folder (no ticks.npz, no flight.mcap)")
    waypoints = _read_waypoints(d / "waypoints.csv")
    events = _read_json(d / "events.json", list, [])
    if not all(isinstance(e, dict) for e in events):
        raise InputError(f"{d / 'events.json'}: every event must be a JSON object")
    maps = _read_maps(d / "map.npz")
    meta = _read_json(d / "meta.json", dict, {})
    return FlightRecord(d, ticks, waypoints, events, maps, meta)
