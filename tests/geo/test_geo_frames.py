"""The local NED frame at home: geodesic distances and azimuths, PX4's sphere, measured distortion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.errors import MapError
from companion.geo import Home, LocalFrame

from .conftest import HOME, expected_ne


@pytest.mark.parametrize("dlat, dlon", [(0.004, 0.005), (-0.03, 0.01), (0.1, -0.12), (0.0, 0.2)])
def test_points_land_at_geodesic_distance_and_azimuth(dlat, dlon):
    frame = LocalFrame(HOME)
    lat, lon = HOME.lat_deg + dlat, HOME.lon_deg + dlon
    ne = frame.geodetic_to_ne(lat, lon)
    np.testing.assert_allclose(ne, expected_ne(HOME, lat, lon), atol=1e-6)
    back_lat, back_lon = frame.ne_to_geodetic(ne)
    assert back_lat == pytest.approx(lat, abs=1e-10) and back_lon == pytest.approx(lon, abs=1e-10)


def test_north_is_north_and_down_is_below_home():
    frame = LocalFrame(HOME)
    lat = [HOME.lat_deg + 0.001, HOME.lat_deg]
    lon = [HOME.lon_deg, HOME.lon_deg + 0.001]
    ned = frame.geodetic_to_ned(lat, lon, [HOME.alt_m - 5.0, HOME.alt_m + 30.0])
    assert ned.shape == (2, 3)
    assert ned[0, 0] > 100 and abs(ned[0, 1]) < 1e-6 and ned[0, 2] == pytest.approx(5.0)
    assert ned[1, 1] > 80 and abs(ned[1, 0]) < 0.01 and ned[1, 2] == pytest.approx(-30.0)


def _px4_project(lat0, lon0, lat, lon):
    """PX4 lib/geo MapProjection::project, written from its equations (sphere R = 6 371 000 m)."""
    r = 6_371_000.0
    p0, l0, p, l = map(math.radians, (lat0, lon0, lat, lon))
    arg = max(-1.0, min(1.0, math.sin(p0) * math.sin(p) + math.cos(p0) * math.cos(p) * math.cos(l - l0)))
    c = math.acos(arg)
    k = c / math.sin(c) if c > 0 else 1.0
    x = k * (math.cos(p0) * math.sin(p) - math.sin(p0) * math.cos(p) * math.cos(l - l0)) * r
    y = k * math.cos(p) * math.sin(l - l0) * r
    return x, y


@pytest.mark.parametrize("dlat, dlon", [(0.004, 0.005), (-0.02, 0.03), (0.05, -0.05)])
def test_px4_sphere_matches_px4s_own_projection(dlat, dlon):
    frame = LocalFrame(HOME, earth="px4_sphere")
    lat, lon = HOME.lat_deg + dlat, HOME.lon_deg + dlon
    np.testing.assert_allclose(frame.geodetic_to_ne(lat, lon), _px4_project(HOME.lat_deg, HOME.lon_deg, lat, lon), atol=1e-3)


def test_px4_sphere_differs_from_the_ellipsoid_by_a_measurable_scale():
    lat, lon = HOME.lat_deg + 0.009, HOME.lon_deg  # about 1 km north
    ellipsoid = LocalFrame(HOME).geodetic_to_ne(lat, lon)[0]
    sphere = LocalFrame(HOME, earth="px4_sphere").geodetic_to_ne(lat, lon)[0]
    assert 1e-4 < abs(sphere - ellipsoid) / ellipsoid < 5e-3


def test_distortion_is_negligible_at_field_scale_and_grows_far_from_home():
    frame = LocalFrame(HOME)
    near = frame.distortion((-500.0, 500.0, -500.0, 500.0))
    far = frame.distortion((100_000.0, 101_000.0, -500.0, 500.0))
    assert near.max_distance_error_m < 1e-4 and near.max_area_scale_error < 1e-8
    # Scale along circles round home grows like rho^2 / (6 R^2): ~4e-5 at 100 km.
    assert 1e-5 < far.max_area_scale_error < 1e-4
    assert far.max_distance_error_m > 100 * near.max_distance_error_m


@pytest.mark.parametrize(
    "args, words", [((float("nan"), 2.0), "lat_deg"), ((91.0, 2.0), "outside"), ((41.0, 200.0), "lon_deg"), ((41.0, 2.0, "x"), "alt_m")]
)
def test_bad_home_refused(args, words):
    with pytest.raises(MapError, match=words):
        Home(*args)


def test_home_from_mavlink_integers():
    h = Home.from_mavlink(418_167_000, 29_833_000, 120_500)
    assert (h.lat_deg, h.lon_deg, h.alt_m) == pytest.approx((41.8167, 2.9833, 120.5))
    with pytest.raises(MapError, match="earth"):
        LocalFrame(h, earth="mars")  # type: ignore[arg-type]
