"""Issue 19: `companion plan` on a georeferenced map writes its plan back georeferenced
(plan.geojson, residual.tif), and both land where the plan was made."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import rasterio

from companion.cli import main
from companion.geo import Home, LocalFrame, load_georeferenced
from companion.geo.plan_export import plan_geojson, residual_grid
from companion.maps import GaussianMixture
from companion.scenario import builtin_path

HOME_TEXT = "34.0936,-118.6017,310"
HOME = Home(34.0936, -118.6017, 310.0)


def test_residual_is_zero_under_the_path_and_the_map_elsewhere():
    gm = GaussianMixture([1.0], [[0.0, 0.0]], [np.eye(2)], bounds=(-10, 10, -10, 10))
    path = np.array([[-5.0, 0.0], [5.0, 0.0]])  # through the peak, along north
    grid = residual_grid(gm, path, 1.0)
    # under the path (well inside the 1 m disc) nothing is left
    assert grid.value(np.array([[0.0, 0.0]]))[0] < 1e-6 * gm.value(np.array([[0.0, 0.0]]))[0]
    # 3 m east of it (beyond the footprint) the map is untouched (bilinear on a 0.2 m grid)
    far = np.array([[0.0, 3.0]])
    assert grid.value(far)[0] == pytest.approx(gm.value(far)[0], rel=0.05)
    # nothing left when the path covers everything there is
    tiny = GaussianMixture([1.0], [[0.0, 0.0]], [0.01 * np.eye(2)], bounds=(-0.5, 0.5, -0.5, 0.5))
    assert residual_grid(tiny, np.array([[0.0, 0.0], [0.1, 0.0]]), 1.0) is None


def test_geojson_is_lon_lat_of_the_waypoints():
    pts = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 200.0]])
    fc = plan_geojson(pts, HOME, properties={"length_m": 300.0})
    feat = fc["features"][0]
    assert feat["geometry"]["type"] == "LineString" and feat["properties"]["length_m"] == 300.0
    lon, lat = np.array(feat["geometry"]["coordinates"]).T
    assert lat[0] == pytest.approx(HOME.lat_deg) and lon[0] == pytest.approx(HOME.lon_deg)
    assert lat[1] > lat[0] and lon[1] == pytest.approx(lon[0], abs=1e-9)  # 100 m north
    assert lon[2] > lon[1]  # then east
    back = LocalFrame(HOME, "px4_sphere").geodetic_to_ne(lat, lon)
    np.testing.assert_allclose(back, pts, atol=1e-3)
    assert plan_geojson(pts[:1], HOME)["features"][0]["geometry"]["type"] == "Point"


def test_plan_on_a_geotiff_writes_both_files_where_the_plan_is(tmp_path, capsys):
    tif = builtin_path("geo", "topanga_canyon_risk.tif")
    cfg = tmp_path / "c.yaml"
    cfg.write_text("planner: {sensor_radius_m: 20.0}\n")
    out = tmp_path / "plan"
    rc = main(["plan", "--map", str(tif), "--home", HOME_TEXT, "--out", str(out), "--budget", "2000",
               "--config", str(cfg), "--quiet"])
    assert rc == 0, capsys.readouterr()
    with open(out / "waypoints.csv") as f:
        wps = np.array([[float(r["x"]), float(r["y"])] for r in csv.DictReader(f)])
    fc = json.loads((out / "plan.geojson").read_text())
    lon, lat = np.array(fc["features"][0]["geometry"]["coordinates"]).T
    np.testing.assert_allclose(LocalFrame(HOME, "px4_sphere").geodetic_to_ne(lat, lon), wps, atol=0.01)
    with rasterio.open(out / "residual.tif") as ds:
        assert ds.crs.to_epsg() == 4326
        assert float(ds.tags()["HOME_LAT_DEG"]) == pytest.approx(HOME.lat_deg)
    # read back at the same home: the residual is the map with the flown swath taken out
    risk, _ = load_georeferenced(tif, HOME, earth="px4_sphere")
    resid, _ = load_georeferenced(out / "residual.tif", HOME, earth="px4_sphere")
    mid = wps[len(wps) // 2][None, :]
    assert risk.value(mid)[0] > 0
    assert resid.value(mid)[0] < 0.05 * risk.value(mid)[0]
    # and a point of the map far from every waypoint keeps its value
    b = risk.bounds
    nn, ee = np.meshgrid(np.linspace(b[0] + 50, b[1] - 50, 25), np.linspace(b[2] + 50, b[3] - 50, 25), indexing="ij")
    grid = np.stack([nn.ravel(), ee.ravel()], axis=1)
    dist = np.min(np.linalg.norm(grid[:, None, :] - wps[None, :, :], axis=2), axis=1)
    far = grid[np.argmax(dist)][None, :]
    assert dist.max() > 60.0
    assert resid.value(far)[0] == pytest.approx(risk.value(far)[0], rel=0.1, abs=1e-3 * risk.values.max())
