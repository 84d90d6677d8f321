"""The ``--map`` of ``companion run`` and ``plan``: a map file in local metres, or a georeferenced
one (GeoTIFF, GeoJSON) placed in the local NED frame of ``--home LAT,LON[,ALT]``.

Georeferenced maps are placed on PX4's sphere (``earth="px4_sphere"``, ``companion.geo``), so the
map lines up with the autopilot's ``LOCAL_POSITION_NED`` rather than the WGS84 ground (1.1 m
apart at 1 km from home).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from companion.errors import InputError
from companion.maps import MapLimits, load_map

__all__ = ["add_home_argument", "parse_home", "read_map", "is_georeferenced", "pending_map"]


def add_home_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--home", metavar="LAT,LON[,ALT]",
                        help="the vehicle's home (degrees, metres AMSL): places a GeoTIFF/GeoJSON --map in local NED")


def is_georeferenced(path) -> bool:
    from companion.geo.loader import GEO_SUFFIXES

    return Path(path).suffix.lower() in GEO_SUFFIXES


def parse_home(text: str):
    """``LAT,LON[,ALT]`` -> ``companion.geo.Home``; ``InputError`` naming the option."""
    from companion.geo import Home

    parts = [p for p in text.replace(" ", "").split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--home: expected LAT,LON[,ALT] in degrees and metres, got {text[:60]!r}") from None
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise InputError(f"--home: expected two or three finite numbers LAT,LON[,ALT], got {text[:60]!r}")
    try:
        return Home(*vals)
    except InputError as exc:  # a latitude or longitude out of range
        raise InputError(f"--home: {exc}") from None


def read_map(path, limits: MapLimits | None, home_text: str | None, say=None):
    """The map at ``path`` in local NED metres (a georeferenced file needs ``home_text``)."""
    if not is_georeferenced(path):
        if home_text is not None:
            raise InputError(f"--home: {path} is in local metres already; --home places GeoTIFF/GeoJSON maps only")
        return load_map(path, limits)
    if home_text is None:
        raise InputError(f"--map {path}: a georeferenced map needs --home LAT,LON[,ALT] here (the vehicle's home)")
    from companion.geo import load_georeferenced

    if not Path(path).is_file():
        raise InputError(f"--map {path}: no such file (or not a regular file)")
    umap, placement = load_georeferenced(path, parse_home(home_text), earth="px4_sphere")
    if say is not None:
        say(f"map placed: {placement.summary()}")
    return umap


def pending_map(path):
    """A georeferenced ``--map`` without ``--home``: read and checked now (``InputError``), placed
    from the vehicle's home in the connect phase (``companion.geo.PendingMap``)."""
    from companion.geo.vehicle_home import PendingMap

    if not Path(path).is_file():
        raise InputError(f"--map {path}: no such file (or not a regular file)")
    pending = PendingMap(Path(path))
    pending.check()
    return pending
