"""Maps written back georeferenced and read again: the same values at the same places."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio

from companion.geo import Home, load_geotiff, utm_crs_for, write_geotiff
from companion.maps import GaussianMixture, GridMap

from .conftest import HOME, centroid


def _smooth_map() -> GridMap:
    gm = GaussianMixture.from_std([0.6, 0.4], [[80.0, -40.0], [-60.0, 90.0]], [[40.0, 60.0], [50.0, 30.0]])
    return gm.discretize(5.0, bounds=(-200.0, 200.0, -250.0, 250.0))


@pytest.mark.parametrize("crs", ["EPSG:4326", "utm", "EPSG:3857"])
def test_round_trip_keeps_values_where_they_were(tmp_path, crs):
    original = _smooth_map()
    path = write_geotiff(tmp_path / "out.tif", original, HOME, crs=crs)
    with rasterio.open(path) as src:
        assert src.crs is not None and not src.transform.is_identity
        assert float(src.tags()["HOME_LAT_DEG"]) == HOME.lat_deg
        if crs == "utm":
            assert src.crs.to_epsg() == 32631
    back, placement = load_geotiff(path, HOME)
    assert placement.resolution_m == pytest.approx(5.0, rel=0.02)
    # Extents agree within a cell or two of resampling.
    np.testing.assert_allclose(back.bounds, original.bounds, atol=2 * original.resolution + 1e-9)
    north, east = back.cell_centers()
    inner = (north > -190) & (north < 190)
    pts = np.stack(np.meshgrid(north[inner], east[(east > -240) & (east < 240)], indexing="ij"), -1)
    peak = original.values.max()
    np.testing.assert_allclose(back.value(pts), original.value(pts), atol=0.01 * peak)


def test_local_crs_round_trip_is_exact(tmp_path):
    original = _smooth_map()
    path = write_geotiff(tmp_path / "local.tif", original, HOME, crs="local", dtype="float64")
    back, placement = load_geotiff(path, HOME)
    assert back.resolution == original.resolution
    np.testing.assert_allclose(back.bounds, original.bounds, atol=1e-6)
    np.testing.assert_allclose(back.values, original.values, rtol=1e-9, atol=1e-15)
    assert placement.filled_cells == 0


def test_hot_node_survives_a_utm_round_trip(tmp_path):
    values = np.zeros((81, 101))
    values[57, 23] = 1.0  # north 57*2 - 80 = 34 m, east 23*2 - 100 = -54 m
    original = GridMap(values, origin=(-80.0, -100.0), resolution=2.0)
    path = write_geotiff(tmp_path / "hot.tif", original, HOME, crs="utm")
    back, _ = load_geotiff(path, HOME)
    assert np.hypot(*(centroid(back) - [34.0, -54.0])) < 0.5


def test_pixels_outside_the_grid_are_nodata(tmp_path):
    path = write_geotiff(tmp_path / "o.tif", _smooth_map(), HOME, crs="EPSG:4326")
    with rasterio.open(path) as src:
        data = src.read(1, masked=True)
    assert data.mask.any() and not data.mask.all()  # the lat/lon box's corners lie beyond the grid


def test_utm_zone_of_home():
    assert utm_crs_for(HOME).to_epsg() == 32631
    assert utm_crs_for(Home(-33.9, 18.4)).to_epsg() == 32734
    assert utm_crs_for(Home(34.09, -118.6)).to_epsg() == 32611


def test_write_needs_a_grid(tmp_path):
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 1.0]])
    with pytest.raises(TypeError, match="GridMap"):
        write_geotiff(tmp_path / "x.tif", gm, HOME)
