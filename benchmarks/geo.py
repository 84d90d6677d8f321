"""Figures for georeferenced maps (issue 19): placement accuracy, projection error, round trips, time.

    python benchmarks/geo.py [--cells N]

Prints, for a home in Catalonia (41.8167 N, 2.9833 E):
* how far a single hot pixel at a known lat/lon lands from its geodesic (north, east) (Geod
  inverse: distance and azimuth from home), for rasters in UTM, WGS84 lat/lon, Web Mercator and
  a rotated UTM grid (error of the mass centroid of the placed map, and of its hottest node);
* the frame's projection error (planar vs geodesic distance between points spread over a 1 km
  square) at 0, 10, 100 and 300 km from home, and PX4's sphere against the WGS84 ellipsoid;
* the worst value error of write -> read round trips (EPSG:4326, UTM, Web Mercator, local);
* the time to read a 1 km x 1 km UTM raster of N x N pixels into the local frame, and to write
  the result back as EPSG:4326.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np
import pyproj
import rasterio
from affine import Affine

from companion.geo import Home, LocalFrame, load_geotiff, write_geotiff
from companion.maps import GaussianMixture

HOME = Home(41.8167, 2.9833, 120.0)
LANDMARK = (41.8208, 2.9884)


def expected_ne(lat: float, lon: float) -> np.ndarray:
    az, _, dist = pyproj.Geod(ellps="WGS84").inv(HOME.lon_deg, HOME.lat_deg, lon, lat)
    return np.array([dist * math.cos(math.radians(az)), dist * math.sin(math.radians(az))])


def write(path, data, crs, transform):
    with rasterio.open(path, "w", driver="GTiff", width=data.shape[1], height=data.shape[0], count=1,
                       dtype="float32", crs=crs, transform=transform) as dst:
        dst.write(data.astype(np.float32), 1)
    return path


def landmark_raster(path, crs, pixel, shape, cell, angle_deg=0.0):
    x, y = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(LANDMARK[1], LANDMARK[0])
    base = Affine.rotation(angle_deg) @ Affine.scale(pixel[0], -pixel[1])
    cx, cy = base @ (cell[1] + 0.5, cell[0] + 0.5)
    data = np.zeros(shape)
    data[cell] = 1.0
    return write(path, data, crs, Affine.translation(x - cx, y - cy) @ base)


def placement_accuracy(tmp: Path) -> None:
    print("landmark placement (hot pixel at 41.8208 N, 2.9884 E; expected by Geod inverse):")
    cases = [
        ("UTM 31N, 2 m", "EPSG:32631", (2.0, 2.0), (300, 320), (40, 260), 0.0),
        ("WGS84, 1e-5 deg", "EPSG:4326", (1e-5, 1e-5), (600, 900), (120, 700), 0.0),
        ("Web Mercator, 3 m", "EPSG:3857", (3.0, 3.0), (400, 400), (100, 250), 0.0),
        ("UTM 31N, 2 m, rotated 25 deg", "EPSG:32631", (2.0, 2.0), (400, 400), (200, 300), 25.0),
    ]
    expected = expected_ne(*LANDMARK)
    for name, crs, pixel, shape, cell, angle in cases:
        grid, placement = load_geotiff(landmark_raster(tmp / "lm.tif", crs, pixel, shape, cell, angle), HOME,
                                       require_home_inside=False)
        north, east = grid.cell_centers()
        n, e = np.meshgrid(north, east, indexing="ij")
        v = grid.values
        c = np.array([(v * n).sum() / v.sum(), (v * e).sum() / v.sum()])
        i, j = np.unravel_index(np.argmax(v), v.shape)
        print(f"  {name:30s} cell {placement.resolution_m:.3g} m: centroid error {np.hypot(*(c - expected)):.4f} m,"
              f" hottest node {np.hypot(north[i] - expected[0], east[j] - expected[1]):.3f} m")


def projection_error() -> None:
    print("projection error over a 1 km square (planar vs geodesic distance, worst pair):")
    frame = LocalFrame(HOME)
    for km in (0, 10, 100, 300):
        d = frame.distortion((km * 1000.0 - 500.0, km * 1000.0 + 500.0, -500.0, 500.0))
        print(f"  {km:4d} km north of home: {d.max_distance_error_m:.3g} m"
              f" (relative {d.max_relative_distance_error:.2g}, area scale {d.max_area_scale_error:.2g})")
    for dist in (100.0, 1000.0):
        lat = HOME.lat_deg + dist / 111_000.0
        ell = LocalFrame(HOME).geodetic_to_ne(lat, HOME.lon_deg)[0]
        sph = LocalFrame(HOME, earth="px4_sphere").geodetic_to_ne(lat, HOME.lon_deg)[0]
        print(f"  PX4 sphere vs WGS84 at {ell:.0f} m north: {sph - ell:+.3f} m")


def round_trips(tmp: Path) -> None:
    print("write -> read round trip (smooth 400 m x 500 m map, 5 m cells; worst error / peak, inner nodes):")
    gm = GaussianMixture.from_std([0.6, 0.4], [[80.0, -40.0], [-60.0, 90.0]], [[40.0, 60.0], [50.0, 30.0]])
    grid = gm.discretize(5.0, bounds=(-200.0, 200.0, -250.0, 250.0))
    for crs in ("EPSG:4326", "utm", "EPSG:3857", "local"):
        back, _ = load_geotiff(write_geotiff(tmp / "rt.tif", grid, HOME, crs=crs), HOME)
        north, east = back.cell_centers()
        pts = np.stack(np.meshgrid(north[np.abs(north) < 190], east[np.abs(east) < 240], indexing="ij"), -1)
        err = np.abs(back.value(pts) - grid.value(pts)).max() / grid.values.max()
        print(f"  {crs:10s}: {err:.2e}")


def timing(tmp: Path, cells: int) -> None:
    x, y = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32631", always_xy=True).transform(HOME.lon_deg, HOME.lat_deg)
    px = 1000.0 / cells
    rng = np.random.default_rng(0)
    data = rng.random((cells, cells))
    path = write(tmp / "big.tif", data, "EPSG:32631", Affine(px, 0, x - 500.0, 0, -px, y + 500.0))
    t0 = time.perf_counter()
    grid, placement = load_geotiff(path, HOME)
    t1 = time.perf_counter()
    write_geotiff(tmp / "back.tif", grid, HOME, crs="EPSG:4326")
    t2 = time.perf_counter()
    print(f"1 km x 1 km UTM raster {cells}x{cells} -> local {grid.shape[0]}x{grid.shape[1]} cells of"
          f" {placement.resolution_m:.3g} m: read {t1 - t0:.2f} s, write EPSG:4326 {t2 - t1:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=1000, help="pixels across the timed 1 km raster")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        placement_accuracy(tmp)
        projection_error()
        round_trips(tmp)
        timing(tmp, args.cells)


if __name__ == "__main__":
    main()
