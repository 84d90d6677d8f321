"""GeoTIFF rasters in UTM, WGS84 and Web Mercator placed in the local NED frame of home."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
import rasterio.errors
from affine import Affine
from rasterio.control import GroundControlPoint

from companion.errors import InputError, MapError
from companion.geo import Home, load_georeferenced, load_geotiff

from .conftest import HOME, LANDMARK, centroid, expected_ne, landmark_raster, write_raster

UTM31N = "EPSG:32631"
T = Affine(2, 0, 5e5, 0, -2, 4.6e6)
MARS_T = Affine(1e-5, 0, 2.98, 0, -1e-5, 41.82)


def test_utm_landmark_lands_within_half_a_metre(tmp_path):
    path = landmark_raster(tmp_path / "utm.tif", UTM31N, pixel=(2.0, 2.0))
    grid, placement = load_geotiff(path, HOME)
    expected = expected_ne(HOME, *LANDMARK)
    assert np.hypot(*(centroid(grid) - expected)) < 0.5
    # The hottest node is the one nearest the landmark (within a cell's half diagonal).
    north, east = grid.cell_centers()
    i, j = np.unravel_index(np.argmax(grid.values), grid.shape)
    assert np.hypot(north[i] - expected[0], east[j] - expected[1]) <= grid.resolution * np.sqrt(0.5) + 1e-9
    assert placement.crs == UTM31N
    assert placement.resolution_m == pytest.approx(2.0, rel=1e-3)  # the source's GSD
    assert placement.home_inside and placement.distance_to_home_m == 0.0
    assert placement.max_projection_error_m < 1e-3


def test_wgs84_landmark_lands_within_half_a_metre(tmp_path):
    # 1e-5 deg pixels: about 1.11 m north-south and 0.83 m east-west at 41.8 N.
    path = landmark_raster(tmp_path / "wgs84.tif", "EPSG:4326", pixel=(1e-5, 1e-5), shape=(600, 900), cell=(120, 700))
    grid, placement = load_geotiff(path, HOME)
    assert np.hypot(*(centroid(grid) - expected_ne(HOME, *LANDMARK))) < 0.5
    assert placement.resolution_m == pytest.approx(0.83, abs=0.01)  # the shorter pixel side on the ground
    assert placement.home_inside


def test_web_mercator_landmark(tmp_path):
    # Web Mercator metres are 1/cos(lat) ~ 1.34 ground metres: a 3 m pixel is about 2.24 m on the ground.
    path = landmark_raster(tmp_path / "merc.tif", "EPSG:3857", pixel=(3.0, 3.0), shape=(400, 400), cell=(100, 250))
    grid, placement = load_geotiff(path, HOME)
    assert np.hypot(*(centroid(grid) - expected_ne(HOME, *LANDMARK))) < 0.5
    assert placement.resolution_m == pytest.approx(3.0 * np.cos(np.radians(HOME.lat_deg)), rel=0.01)


@pytest.mark.parametrize("angle_deg, pixel", [(25.0, (2.0, 2.0)), (-70.0, (1.5, 2.5)), (0.0, (2.0, -2.0))])
def test_rotated_or_south_up_geotransform_is_handled(tmp_path, angle_deg, pixel):
    path = landmark_raster(tmp_path / "rot.tif", UTM31N, pixel=pixel, angle_deg=angle_deg, shape=(400, 400), cell=(200, 300))
    grid, placement = load_geotiff(path, HOME, require_home_inside=False)
    assert np.hypot(*(centroid(grid) - expected_ne(HOME, *LANDMARK))) < 0.5
    if angle_deg:
        assert placement.filled_cells > 0  # a rotated footprint leaves corners of the north/east box empty


def test_map_without_home_refused_with_distance_then_accepted_with_flag(tmp_path):
    # A 400 m square whose southern edge lies about 2 km north of home (pixel centres from 2 km).
    south_lat = 41.8167 + 2000.0 / 111_080.0
    x, y = __import__("pyproj").Transformer.from_crs("EPSG:4326", UTM31N, always_xy=True).transform(HOME.lon_deg, south_lat)
    data = np.ones((200, 200), np.float32)
    path = write_raster(tmp_path / "far.tif", data, UTM31N, Affine(2.0, 0, x - 200.0, 0, -2.0, y + 401.0))
    with pytest.raises(MapError) as err:
        load_geotiff(path, HOME)
    msg = str(err.value)
    assert msg.startswith(str(path)) and "does not contain home" in msg and "require_home_inside" in msg
    distance = float(msg.split(" is ")[1].split(" m away")[0])
    expected = expected_ne(HOME, south_lat, HOME.lon_deg)[0]  # about 2000 m
    assert abs(distance - expected) < 2.5  # within a cell (nodes snap inward)
    grid, placement = load_geotiff(path, HOME, require_home_inside=False)
    assert not placement.home_inside
    assert placement.distance_to_home_m == pytest.approx(distance, abs=0.05)
    assert grid.bounds[0] > 1990.0


def test_nodata_reads_as_zero_and_is_counted(tmp_path):
    data = np.full((50, 60), 2.0, np.float32)
    data[10:20, 5:9] = -9999.0
    lm = landmark_raster(tmp_path / "ref.tif", UTM31N, pixel=(2.0, 2.0))
    with rasterio.open(lm) as ref:
        transform = ref.transform
    path = write_raster(tmp_path / "nodata.tif", data, UTM31N, transform @ Affine.translation(100, 0), nodata=-9999.0)
    grid, placement = load_geotiff(path, HOME, require_home_inside=False)
    assert placement.nodata_cells == 40
    assert grid.values.min() == 0.0 and grid.values.max() == pytest.approx(2.0)


def _gcp_only_raster(path):
    gcps = [GroundControlPoint(0, 0, 2.98, 41.82), GroundControlPoint(0, 20, 2.99, 41.82), GroundControlPoint(20, 0, 2.98, 41.81)]
    profile = dict(driver="GTiff", width=20, height=20, count=1, dtype="float32", gcps=gcps, crs="EPSG:4326")
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(np.ones((20, 20), np.float32), 1)
    return path


def _two_band_raster(path):
    with rasterio.open(
        path, "w", driver="GTiff", width=20, height=20, count=2, dtype="float32", crs=UTM31N, transform=T
    ) as dst:
        dst.write(np.ones((2, 20, 20), np.float32))
    return path


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda p: write_raster(p, np.ones((20, 20)), None, Affine(2.0, 0, 500000, 0, -2.0, 4600000)), "no CRS"),
        (lambda p: write_raster(p, np.ones((20, 20)), UTM31N, Affine.identity()), "no geotransform"),
        (lambda p: write_raster(p, np.where(np.eye(20) > 0, np.nan, 1.0), UTM31N, T), "no nodata value"),
        (lambda p: write_raster(p, -np.ones((20, 20)), UTM31N, T), "negative value"),
        (lambda p: write_raster(p, np.ones((20, 20)), "+proj=longlat +R=3396190 +no_defs", MARS_T), "not on the Earth"),
        (lambda p: write_raster(p, np.ones((20, 20)), UTM31N, Affine(2, 0, 5e5, 0, 0, 4.6e6)), "degenerate"),
        (lambda p: p.write_bytes(b"this is not a tiff") and p, "not a readable GeoTIFF"),
        (lambda p: write_raster(p, np.ones((20, 20)), "EPSG:4978", T), "Geocentric"),
        (lambda p: write_raster(p, np.ones((20, 20)), 'LOCAL_CS["site",UNIT["metre",1]]', T), "neither geographic nor projected"),
        (_gcp_only_raster, "ground control points only"),
        (_two_band_raster, "2 bands"),
    ],
)
@pytest.mark.filterwarnings("ignore::rasterio.errors.NotGeoreferencedWarning")
def test_bad_rasters_refused_naming_the_file(tmp_path, make, words):
    path = make(tmp_path / "bad.tif")
    with pytest.raises(InputError) as err:
        load_geotiff(path, HOME, require_home_inside=False)
    assert str(err.value).startswith(str(path)) and words in str(err.value)
    assert "\n" not in str(err.value)


def test_huge_rasters_refused_by_a_configurable_limit(tmp_path):
    path = landmark_raster(tmp_path / "big.tif", UTM31N, pixel=(2.0, 2.0))  # 300 x 320 pixels
    with pytest.raises(MapError, match=r"320x300 pixels is more than the 50000 allowed"):
        load_geotiff(path, HOME, max_cells=50_000)
    grid, _ = load_geotiff(path, HOME, max_cells=200_000)
    assert grid.values.size <= 200_000


def test_coarser_resolution_averages_and_keeps_the_landmark(tmp_path):
    path = landmark_raster(tmp_path / "utm.tif", UTM31N, pixel=(1.0, 1.0), shape=(600, 600), cell=(50, 500))
    grid, placement = load_georeferenced(path, HOME, resolution_m=4.0)
    assert placement.resolution_m == 4.0
    assert np.hypot(*(centroid(grid) - expected_ne(HOME, *LANDMARK))) < 2.0  # within half a coarse cell
    assert grid.values.max() == pytest.approx(1.0 / 16.0, rel=0.3)  # the hot pixel's mass spread over a 4x4 block


def test_far_map_refused_when_projection_error_exceeds_the_limit(tmp_path):
    far_home = Home(HOME.lat_deg - 3.0, HOME.lon_deg, 0.0)  # ~330 km south of the raster
    path = landmark_raster(tmp_path / "utm.tif", UTM31N, pixel=(2.0, 2.0))
    with pytest.raises(MapError, match="projection error"):
        load_geotiff(path, far_home, require_home_inside=False, max_projection_error_m=0.01)
    _, placement = load_geotiff(path, far_home, require_home_inside=False)
    assert 0.01 < placement.max_projection_error_m < 1.0


def test_unknown_suffix_refused(tmp_path):
    with pytest.raises(MapError, match="unknown georeferenced map format"):
        load_georeferenced(tmp_path / "map.png", HOME)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"resolution_m": -1.0}, "resolution_m"),
        ({"max_cells": 0}, "max_cells"),
        ({"max_projection_error_m": float("nan")}, "max_projection_error_m"),
    ],
)
def test_bad_options_refused(tmp_path, kwargs, words):
    path = landmark_raster(tmp_path / "utm.tif", UTM31N, pixel=(2.0, 2.0))
    with pytest.raises(MapError, match=words):
        load_geotiff(path, HOME, **kwargs)


def test_all_nodata_raster_refused_naming_the_file(tmp_path):
    lm = landmark_raster(tmp_path / "ref.tif", UTM31N, pixel=(2.0, 2.0))
    with rasterio.open(lm) as ref:
        transform = ref.transform
    path = write_raster(tmp_path / "empty.tif", np.full((300, 320), -1.0), UTM31N, transform, nodata=-1.0)
    with pytest.raises(MapError, match=r"empty.tif: total mass is zero"):
        load_geotiff(path, HOME)


def test_placement_summary_is_one_line_with_the_figures(tmp_path):
    path = landmark_raster(tmp_path / "utm.tif", UTM31N, pixel=(2.0, 2.0))
    _, placement = load_geotiff(path, HOME)
    line = placement.summary()
    assert "\n" not in line and line.startswith(str(path))
    assert "EPSG:32631" in line and "2 m cells" in line and "contains home" in line and "projection error" in line
