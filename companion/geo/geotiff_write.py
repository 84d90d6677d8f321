"""Write a local ``GridMap`` back as a georeferenced GeoTIFF (for ``companion plan``, the estimator).

``crs`` is ``"EPSG:4326"`` (WGS84 lat/lon, the default), ``"utm"`` (the home's UTM zone, WGS84,
by the plain 6-degree rule), ``"local"`` (the home's azimuthal equidistant frame itself: exact,
no resampling) or any CRS string pyproj understands. The raster is north-up in that CRS, with a
pixel about the grid's cell on the ground; each pixel centre is carried exactly into the local
frame and sampled bilinearly between the grid's nodes. Pixels beyond half a cell outside the grid
are nodata (NaN). The home is kept in the tags ``HOME_LAT_DEG``, ``HOME_LON_DEG``, ``HOME_ALT_M``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyproj
import rasterio
from affine import Affine

from companion.errors import MapError
from companion.geo.frames import EarthModel, Home, LocalFrame
from companion.geo.geotiff import check_crs
from companion.geo.resample import bilinear_at_pixels
from companion.maps import GridMap

__all__ = ["write_geotiff", "utm_crs_for"]

_MAX_PIXELS = 100_000_000


def utm_crs_for(home: Home) -> pyproj.CRS:
    """The WGS84 UTM zone of ``home`` (EPSG 326zz north, 327zz south; 6-degree zones)."""
    zone = min(int(math.floor((home.lon_deg + 180.0) / 6.0)) + 1, 60)
    return pyproj.CRS.from_epsg((32600 if home.lat_deg >= 0 else 32700) + zone)


def _target_crs(crs: str, home: Home, frame: LocalFrame) -> pyproj.CRS:
    if crs == "local":
        return frame.crs
    if crs == "utm":
        return utm_crs_for(home)
    return check_crs(crs, "write_geotiff")


def _node_hull(grid: GridMap, per_edge: int = 33) -> np.ndarray:
    """(north, east) along the boundary of the cells around the grid's nodes."""
    h = 0.5 * grid.resolution
    n0, n1, e0, e1 = grid.bounds[0] - h, grid.bounds[1] + h, grid.bounds[2] - h, grid.bounds[3] + h
    s = np.linspace(0.0, 1.0, per_edge)
    north = np.concatenate([n0 + (n1 - n0) * s, np.full(per_edge, n1), n1 - (n1 - n0) * s, np.full(per_edge, n0)])
    east = np.concatenate([np.full(per_edge, e0), e0 + (e1 - e0) * s, np.full(per_edge, e1), e1 - (e1 - e0) * s])
    return np.stack([north, east], axis=-1)


def _resampled(grid: GridMap, frame: LocalFrame, target: pyproj.CRS, what: str) -> tuple[np.ndarray, Affine]:
    fwd = pyproj.Transformer.from_crs(frame.crs, target, always_xy=True)
    back = pyproj.Transformer.from_crs(target, frame.crs, always_xy=True)
    hull = _node_hull(grid)
    hx, hy = (np.asarray(a, float) for a in fwd.transform(hull[:, 1], hull[:, 0]))
    d = grid.resolution
    ox, oy = (np.asarray(a, float) for a in fwd.transform([0.0, d, 0.0], [0.0, 0.0, d]))  # home, +east, +north
    px = math.hypot(ox[1] - ox[0], oy[1] - oy[0])
    py = math.hypot(ox[2] - ox[0], oy[2] - oy[0])
    if not all(map(math.isfinite, (px, py, *hx, *hy))) or px <= 0 or py <= 0:
        raise MapError(f"{what}: the map cannot be expressed in {target.name}")
    width = int(math.ceil((hx.max() - hx.min()) / px))
    height = int(math.ceil((hy.max() - hy.min()) / py))
    if width * height > _MAX_PIXELS:
        raise MapError(f"{what}: {width}x{height} pixels in {target.name} is more than the {_MAX_PIXELS} allowed")
    transform = Affine(px, 0.0, hx.min(), 0.0, -py, hy.max())
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    x, y = transform @ (cols, rows)
    east, north = (np.asarray(a, float) for a in back.transform(x, y))
    # Node index space of the grid is the pixel-centre index space of bilinear_at_pixels.
    u = (north - grid.origin[0]) / d
    w = (east - grid.origin[1]) / d
    ok = np.isfinite(u) & np.isfinite(w)
    sample, inside = bilinear_at_pixels(grid.values, np.where(ok, w, -1.0) + 0.5, np.where(ok, u, -1.0) + 0.5)
    return np.where(inside & ok, sample, np.nan), transform


def write_geotiff(
    path,
    grid_map: GridMap,
    home: Home,
    crs: str = "EPSG:4326",
    *,
    earth: EarthModel = "wgs84",
    dtype: str = "float32",
) -> Path:
    """Write ``grid_map`` (local NED of ``home``) as a single-band GeoTIFF in ``crs``; returns the path."""
    if not isinstance(grid_map, GridMap):
        raise TypeError(f"write_geotiff: need a GridMap, got {type(grid_map).__name__} (discretize a mixture first)")
    if dtype not in ("float32", "float64"):
        raise ValueError(f"write_geotiff: dtype must be 'float32' or 'float64', got {dtype!r}")
    path = Path(path)
    frame = LocalFrame(home, earth)
    target = _target_crs(crs, home, frame)
    d = grid_map.resolution
    if target == frame.crs:
        data = grid_map.values[::-1, :]  # row 0 is the northmost
        transform = Affine(d, 0.0, grid_map.bounds[2] - d / 2, 0.0, -d, grid_map.bounds[1] + d / 2)
    else:
        data, transform = _resampled(grid_map, frame, target, str(path))
    profile = dict(
        driver="GTiff", width=data.shape[1], height=data.shape[0], count=1, dtype=dtype,
        crs=rasterio.crs.CRS.from_wkt(target.to_wkt()), transform=transform, nodata=float("nan"),
        compress="deflate", predictor=3,
    )
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(data.astype(dtype), 1)
        dst.update_tags(HOME_LAT_DEG=repr(home.lat_deg), HOME_LON_DEG=repr(home.lon_deg), HOME_ALT_M=repr(home.alt_m))
    return path
