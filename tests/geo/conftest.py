"""Helpers for the georeferenced-map tests: rasters written with rasterio, expected points by Geod."""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest
import rasterio
from affine import Affine

from companion.geo import Home

# A home in the Vall d'Aro (Catalonia) and a landmark about 0.6 km north-east of it.
HOME = Home(41.8167, 2.9833, 120.0)
LANDMARK = (41.8208, 2.9884)  # lat, lon


def expected_ne(home: Home, lat: float, lon: float) -> np.ndarray:
    """(north, east) of a point from home by the WGS84 geodesic: distance and azimuth."""
    az, _, dist = pyproj.Geod(ellps="WGS84").inv(home.lon_deg, home.lat_deg, lon, lat)
    return np.array([dist * math.cos(math.radians(az)), dist * math.sin(math.radians(az))])


def write_raster(path, data, crs, transform, nodata=None, dtype="float32"):
    data = np.asarray(data)
    profile = dict(driver="GTiff", width=data.shape[1], height=data.shape[0], count=1, dtype=dtype, transform=transform)
    if crs is not None:
        profile["crs"] = crs
    if nodata is not None:
        profile["nodata"] = nodata
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(data.astype(dtype), 1)
    return path


def landmark_raster(path, crs, pixel, shape=(300, 320), cell=(40, 260), angle_deg=0.0, lat_lon=LANDMARK):
    """A raster in ``crs`` whose pixel ``cell`` (row, col) has its centre on the landmark and is the
    only non-zero pixel. ``pixel`` is (x size, y size) in CRS units; ``angle_deg`` rotates the grid."""
    x, y = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lat_lon[1], lat_lon[0])
    r, c = cell
    base = Affine.rotation(angle_deg) @ Affine.scale(pixel[0], -pixel[1])
    # Put pixel centre (c + 0.5, r + 0.5) on (x, y).
    cx, cy = base @ (c + 0.5, r + 0.5)
    transform = Affine.translation(x - cx, y - cy) @ base
    data = np.zeros(shape, np.float32)
    data[r, c] = 1.0
    return write_raster(path, data, crs, transform)


def centroid(grid) -> np.ndarray:
    """Mass centroid (north, east) of a GridMap's values."""
    north, east = grid.cell_centers()
    n, e = np.meshgrid(north, east, indexing="ij")
    v = grid.values
    return np.array([(v * n).sum() / v.sum(), (v * e).sum() / v.sum()])


@pytest.fixture
def home() -> Home:
    return HOME
