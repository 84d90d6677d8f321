"""Publishing maps where ``companion run --map PATH`` watches them (issue 12 item 4).

``write_atomically(path, data)`` writes a temporary file in the same folder, fsyncs it, renames
it over ``path`` with ``os.replace`` and fsyncs the folder, so a watcher sees either the old
file or the new one, never a partial one. ``publish_map_file(source, path)`` validates
``source`` (``load_map`` with its limits) and publishes it: the bytes as they are when the
formats match, else (``path`` ending in ``.npz``) as a grid; the published file is read back
and checked before it replaces ``path``. ``grid_npz_bytes(grid)`` is the ``.npz`` of a
``GridMap`` (arrays ``values`` and ``bounds``).
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

import numpy as np

from companion.errors import InputError, MapError
from companion.maps.grid import GridMap
from companion.maps.io import load_map, parse_map
from companion.maps.limits import MapLimits
from companion.maps.mixture import GaussianMixture
from mavwire.safefile import read_regular_file

__all__ = ["write_atomically", "grid_npz_bytes", "map_bytes_for", "publish_map_file", "PUBLISHABLE"]

PUBLISHABLE = (".yaml", ".yml", ".npz", ".csv")  # formats that hold their own bounds


def write_atomically(path, data: bytes) -> None:
    """Replace ``path`` by a file holding ``data``: temp file beside it, fsync, ``os.replace``."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"{path}: cannot write in {folder} ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise InputError(f"{path}: cannot publish ({exc.strerror or exc})") from None
    try:
        dfd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def grid_npz_bytes(grid: GridMap, version: int | None = None) -> bytes:
    """The ``.npz`` file of ``grid``: arrays ``values`` and ``bounds``, and ``version`` (the
    publisher's number of this map: a fleet's members agree on it) when given."""
    buf = io.BytesIO()
    extra = {} if version is None else {"version": np.int64(int(version))}
    np.savez(buf, values=grid.values, bounds=np.array(grid.bounds, dtype=float), **extra)
    return buf.getvalue()


def map_bytes_for(umap, path, resolution: float = 0.2) -> bytes:
    """The bytes of ``umap`` as a ``.npz`` grid (a mixture sampled at ``resolution`` m)."""
    if Path(path).suffix.lower() != ".npz":
        raise InputError(f"{path}: a map object is published as a .npz grid")
    grid = umap if isinstance(umap, GridMap) else umap.discretize(resolution) if isinstance(umap, GaussianMixture) else None
    if grid is None:
        raise InputError(f"{path}: cannot publish a {type(umap).__name__}")
    return grid_npz_bytes(grid)


def publish_map_file(source, path, limits: MapLimits | None = None, resolution: float = 0.2):
    """Validate the map file ``source`` and publish it atomically at ``path``; returns the map."""
    limits = limits or MapLimits()
    source, path = Path(source), Path(path)
    dst = path.suffix.lower()
    if dst not in PUBLISHABLE:
        raise InputError(f"--to {path}: a watched map must hold its bounds: use .yaml, .npz or .csv")
    umap = load_map(source, limits)
    if source.suffix.lower() == dst or {source.suffix.lower(), dst} == {".yaml", ".yml"}:
        data, _ = read_regular_file(source, limits.max_file_bytes, str(source), MapError)
    elif dst == ".npz":
        data = map_bytes_for(umap, path, resolution)
    else:
        raise InputError(f"--to {path}: a {source.suffix or 'no-suffix'} map can be published as {source.suffix} or .npz")
    parse_map(data, path, limits)  # what is published reads back as a valid map
    write_atomically(path, data)
    return umap
