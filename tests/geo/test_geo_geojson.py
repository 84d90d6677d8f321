"""GeoJSON mixtures in lon/lat placed as a GaussianMixture in the local NED frame of home."""

from __future__ import annotations

import json

import numpy as np
import pytest

from companion.errors import MapError
from companion.geo import load_georeferenced, load_geojson
from companion.maps import GaussianMixture

from .conftest import HOME, expected_ne

A = (41.8190, 2.9870)  # lat, lon
B = (41.8140, 2.9800)


def _point(lat, lon, **props):
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]}, "properties": props}


def _collection(features, **extra):
    return {"type": "FeatureCollection", "features": features, **extra}


def _write(tmp_path, data, name="mix.geojson"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


BBOX = [2.975, 41.810, 2.995, 41.825]


def test_components_land_at_their_geodesic_points_with_their_spreads(tmp_path):
    cov = [[900.0, 200.0], [200.0, 1600.0]]
    path = _write(tmp_path, _collection([_point(*A, weight=0.6, std_m=[30.0, 40.0]), _point(*B, weight=0.4, cov_m2=cov)], bbox=BBOX))
    gm, placement = load_georeferenced(path, HOME)
    assert isinstance(gm, GaussianMixture)
    np.testing.assert_allclose(gm.means[0], expected_ne(HOME, *A), atol=0.01)
    np.testing.assert_allclose(gm.means[1], expected_ne(HOME, *B), atol=0.01)
    np.testing.assert_allclose(gm.covariances[0], np.diag([900.0, 1600.0]))
    np.testing.assert_allclose(gm.covariances[1], cov)
    np.testing.assert_allclose(gm.weights, [0.6, 0.4])
    # Bounds: the bbox's south-west and north-east corners, by the geodesic.
    sw, ne = expected_ne(HOME, BBOX[1], BBOX[0]), expected_ne(HOME, BBOX[3], BBOX[2])
    assert gm.bounds[0] == pytest.approx(sw[0], abs=1.0) and gm.bounds[1] == pytest.approx(ne[0], abs=1.0)
    assert gm.bounds[2] == pytest.approx(sw[1], abs=1.0) and gm.bounds[3] == pytest.approx(ne[1], abs=1.0)
    assert placement.home_inside and placement.resolution_m is None and placement.crs == "EPSG:4326"
    assert placement.source_bounds == tuple(BBOX)
    # The peak of the mixture is at its heavier, tighter component.
    assert gm.value(gm.means[0]) > gm.value(gm.means[1])


def test_bounds_from_a_polygon_feature(tmp_path):
    ring = [[2.975, 41.810], [2.995, 41.810], [2.995, 41.825], [2.975, 41.825], [2.975, 41.810]]
    poly = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}, "properties": {"role": "bounds"}}
    path = _write(tmp_path, _collection([_point(*A, weight=1.0, std_m=25.0), poly]))
    gm, _ = load_geojson(path, HOME)
    north_edge = expected_ne(HOME, 41.825, HOME.lon_deg)[0]
    assert gm.bounds[1] == pytest.approx(north_edge, abs=1.0)
    assert len(gm) == 1


def test_map_without_home_refused_then_accepted(tmp_path):
    bbox = [2.975, 41.830, 2.995, 41.845]  # starts about 1.48 km north of home
    path = _write(tmp_path, _collection([_point(41.835, 2.985, weight=1.0, std_m=30.0)], bbox=bbox))
    with pytest.raises(MapError, match=r"does not contain home .* m away"):
        load_geojson(path, HOME)
    _, placement = load_geojson(path, HOME, require_home_inside=False)
    assert placement.distance_to_home_m == pytest.approx(expected_ne(HOME, 41.830, HOME.lon_deg)[0], abs=1.0)


@pytest.mark.parametrize(
    "data, words",
    [
        (_collection([_point(*A, weight=1.0, std_m=30.0)]), "bbox"),
        (_collection([_point(*A, weight=-1.0, std_m=30.0)], bbox=BBOX), "negative weight"),
        (_collection([_point(*A, weight=1.0)], bbox=BBOX), "std_m"),
        (_collection([_point(*A, weight=1.0, std_m=0.0)], bbox=BBOX), "positive"),
        (_collection([_point(*A, weight=1.0, cov_m2=[[1, 2], [2, 1]])], bbox=BBOX), "positive definite"),
        (_collection([_point(*A, weight=1.0, std_m=30.0)], bbox=BBOX, crs={"type": "name", "properties": {"name": "EPSG:32631"}}),
         "not WGS84"),
        (_collection([_point(95.0, 2.98, weight=1.0, std_m=30.0)], bbox=BBOX), "not [longitude, latitude]"),
        (_collection([], bbox=BBOX), "non-empty"),
        ({"type": "Feature"}, "FeatureCollection"),
        (_collection([{"type": "Feature", "geometry": {"type": "LineString", "coordinates": []}}], bbox=BBOX), "LineString"),
    ],
)
def test_bad_geojson_refused_naming_the_file(tmp_path, data, words):
    path = _write(tmp_path, data)
    with pytest.raises(MapError) as err:
        load_geojson(path, HOME, require_home_inside=False)
    assert str(err.value).startswith(str(path)) and words in str(err.value)


def test_nan_in_json_refused(tmp_path):
    path = tmp_path / "nan.geojson"
    text = json.dumps(_collection([_point(*A, weight=1.0, std_m=30.0)], bbox=BBOX)).replace('"weight": 1.0', '"weight": NaN')
    path.write_text(text)
    with pytest.raises(MapError, match="finite number"):
        load_geojson(path, HOME)


def test_not_json_refused(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(MapError, match="not valid JSON"):
        load_georeferenced(path, HOME)
