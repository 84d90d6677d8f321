"""A plan written back georeferenced (issue 19): what `companion plan` made of a GeoTIFF/GeoJSON
map, in coordinates a GIS or a ground station reads.

- ``residual.tif``: the map after the plan's coverage, ``h (1 - c)`` (eq. 1.2's union of the
  footprints along the planned path, the score's own raster), as a GeoTIFF in WGS84 lat/lon
  (``write_geotiff``), the home in its tags;
- ``plan.geojson``: the waypoints as a GeoJSON LineString (lon, lat; RFC 7946), with the plan's
  length and score as properties.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from companion.evaluation.metrics import CoverageRaster
from companion.geo.frames import EarthModel, Home, LocalFrame
from companion.geo.geotiff_write import write_geotiff
from companion.maps import GridMap

__all__ = ["residual_grid", "plan_geojson", "export_plan"]


def residual_grid(umap, path_xy, sensor) -> GridMap | None:
    """The residual ``h (1 - c)`` after flying ``path_xy`` (n, 2) with ``sensor`` (a radius or
    a ``Footprint``), on a square grid over the map's bounds at the coverage raster's cell;
    None when nothing is left (the plan covered all of the map's mass)."""
    raster = CoverageRaster(umap, sensor)
    pts = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    if len(pts) > 1:
        raster.stamp_path(pts)
    elif len(pts) == 1:
        raster.stamp_points(pts)
    b = raster.bounds
    d = min(raster.cell_north, raster.cell_east)
    n0 = max(4, int(math.floor((b[1] - b[0]) / d)) + 1)
    n1 = max(4, int(math.floor((b[3] - b[2]) / d)) + 1)
    north = b[0] + d * np.arange(n0)
    east = b[2] + d * np.arange(n1)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    i = np.clip(((nn - b[0]) / raster.cell_north).astype(int), 0, raster.shape[0] - 1)
    j = np.clip(((ee - b[2]) / raster.cell_east).astype(int), 0, raster.shape[1] - 1)
    values = umap.value(np.stack([nn, ee], axis=-1)) * (1.0 - raster.coverage[i, j])
    values = np.clip(values, 0.0, None)
    if not values.sum() > 0:
        return None
    return GridMap(values, origin=(b[0], b[2]), resolution=d)


def plan_geojson(path_xy, home: Home, *, earth: EarthModel = "px4_sphere", properties: dict | None = None) -> dict:
    """The waypoints ``path_xy`` (n, 2) local (north, east) of ``home`` as a GeoJSON Feature
    (a LineString, or a Point for one waypoint) in lon/lat degrees."""
    pts = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        raise ValueError("plan_geojson: no waypoints")
    lat, lon = LocalFrame(home, earth).ne_to_geodetic(pts)
    coords = [[round(float(a), 9), round(float(b), 9)] for a, b in zip(lon, lat)]
    geometry = {"type": "Point", "coordinates": coords[0]} if len(coords) == 1 else {"type": "LineString", "coordinates": coords}
    props = {"home_lat_deg": home.lat_deg, "home_lon_deg": home.lon_deg, "home_alt_m": home.alt_m, "waypoints": len(coords)}
    props.update(properties or {})
    return {"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": geometry, "properties": props}]}


def export_plan(out, umap, path_xy, sensor, home: Home, *, earth: EarthModel = "px4_sphere",
                properties: dict | None = None) -> list[Path]:
    """Write ``plan.geojson`` and (when any mass is left) ``residual.tif`` into ``out``; returns
    the paths written."""
    out = Path(out)
    written = []
    gj = out / "plan.geojson"
    gj.write_text(json.dumps(plan_geojson(path_xy, home, earth=earth, properties=properties)), encoding="utf-8")
    written.append(gj)
    grid = residual_grid(umap, path_xy, sensor)
    if grid is not None:
        written.append(write_geotiff(out / "residual.tif", grid, home, "EPSG:4326", earth=earth))
    return written
