"""The shipped real-place example: made by its script, small, and placed around Topanga."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio

from companion.geo import Home, load_georeferenced
from companion.geo.example import EXAMPLE_LAT_DEG, EXAMPLE_LON_DEG, GEOJSON_NAME, RASTER_NAME, main, write_example

FOLDER = Path(__file__).resolve().parents[2] / "configs" / "geo"
SHIPPED = FOLDER / RASTER_NAME
HOME = Home(EXAMPLE_LAT_DEG, EXAMPLE_LON_DEG, 230.0)


def test_shipped_files_are_what_the_script_makes(tmp_path):
    made, made_json = write_example(tmp_path)
    with rasterio.open(SHIPPED) as a, rasterio.open(made) as b:
        assert a.crs == b.crs and a.transform == b.transform
        np.testing.assert_array_equal(a.read(1), b.read(1))
    assert SHIPPED.stat().st_size < 300_000
    assert (FOLDER / GEOJSON_NAME).read_text() == made_json.read_text()


def test_example_mixture_puts_the_hot_spots_where_the_raster_has_them():
    gm, placement = load_georeferenced(FOLDER / GEOJSON_NAME, HOME)
    grid, _ = load_georeferenced(SHIPPED, HOME)
    assert len(gm) == 3 and placement.home_inside
    np.testing.assert_allclose(gm.bounds, grid.bounds, atol=15.0)  # the same square kilometre
    # Each spot is a local maximum of the raster: its value beats the ring 60 m around it.
    for mean in gm.means:
        ring = mean + 60.0 * np.stack([np.cos(np.linspace(0, 6.28, 12)), np.sin(np.linspace(0, 6.28, 12))], -1)
        assert grid.value(mean) > grid.value(ring).max()


def test_example_covers_a_square_kilometre_around_topanga():
    grid, placement = load_georeferenced(SHIPPED, HOME)
    assert placement.crs == "EPSG:32611" and placement.home_inside
    assert placement.resolution_m == pytest.approx(10.0, rel=0.01)
    n0, n1, e0, e1 = placement.local_bounds
    assert 980 <= n1 - n0 <= 1010 and 980 <= e1 - e0 <= 1010
    assert abs(n0 + n1) < 20 and abs(e0 + e1) < 20  # centred on Topanga
    assert placement.max_projection_error_m < 1e-3
    # The hottest spot is the road turnout 250 m south, 120 m east of the centre (to a cell or two).
    north, east = grid.cell_centers()
    i, j = np.unravel_index(np.argmax(grid.values), grid.shape)
    assert np.hypot(north[i] + 250.0, east[j] - 120.0) < 25.0


def test_script_usage_line(capsys):
    assert main([]) == 2
    assert "usage" in capsys.readouterr().err
