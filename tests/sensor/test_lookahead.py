"""Issue 15: planning the footprint's path for a forward camera (``companion.sensor.lookahead``)."""

import math

import numpy as np
import pytest

from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from companion.sensor import Camera, Detection
from companion.sensor.lookahead import Centred, look_ahead, vehicle_path

DET = Detection(half_range_m=3.0, incidence_exponent=1.0)


def test_look_ahead_is_zero_for_a_down_camera_and_ahead_for_a_pitched_one():
    down = Camera(60.0, 45.0, 0.0, False, DET, altitude_m=1.5)
    fwd = Camera(60.0, 45.0, 30.0, False, DET, altitude_m=1.5)
    assert abs(look_ahead(down)) < 1e-9
    q = fwd.ground_quad(1.5)
    d = look_ahead(fwd)
    assert q[:, 0].min() < d < q[:, 0].max()  # inside the footprint, ahead of the vehicle
    # the detection falls with range: the centroid is nearer than the trapezoid's own centroid
    # (which is past the middle of its depth: the far edge is the wide one)
    assert d < 0.5 * (q[:, 0].min() + q[:, 0].max()) + 0.2
    # Centred moves the footprint back by d: its own look-ahead is zero, on any heading
    c = Centred(fwd)
    assert abs(look_ahead(c)) < 1e-3 * fwd.swath
    assert c.swath == fwd.swath and c.area == fwd.area and c.looks == fwd.looks
    east = c.at(1.5, (0.0, 0.0, math.pi / 2))
    x = np.linspace(-3.5, 3.5, 141)
    w = east.weights(x[:, None], x[None, :], x[1] - x[0])
    assert abs((w.sum(axis=0) * x).sum() / w.sum()) < 0.01  # east: centred too
    high = c.at_altitude(3.0)  # recomputed at the new altitude: under 2 d (worse looks far out)
    assert high.d == pytest.approx(look_ahead(fwd.at_altitude(3.0))) and d < high.d < 2.0 * d


def test_vehicle_path_on_a_straight_leg_is_the_path_moved_back_by_d():
    f = np.array([[0.0, 0.0], [10.0, 0.0]])
    v = vehicle_path(f, 1.5, spacing=0.1)
    assert np.allclose(v[:, 1], 0.0) and np.allclose(v[:, 0], np.linspace(0.0, 10.0, len(v)) - 1.5)


def test_vehicle_path_on_a_circle_settles_on_radius_sqrt_r2_minus_d2():
    th = np.linspace(0.0, 8.0 * math.pi, 4000)
    r, d = 3.0, 1.0
    f = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    v = vehicle_path(f, d)
    tail = np.hypot(v[-800:, 0], v[-800:, 1])
    assert tail.mean() == pytest.approx(math.sqrt(r * r - d * d), rel=0.02)
    # and its footprint, d ahead along its heading, is back on the circle
    t = np.gradient(v, axis=0)
    t /= np.hypot(t[:, 0], t[:, 1])[:, None]
    assert np.hypot(*(v + d * t)[-800:].T).mean() == pytest.approx(r, rel=0.02)


def test_the_trailer_path_puts_the_camera_footprint_where_the_plan_put_the_centred_one():
    """A lane planned for the footprint, flown as the trailer path by the forward camera,
    covers the lane's own strip: the ground the centred footprint would have seen."""
    fwd = Camera(60.0, 45.0, 30.0, False, DET, altitude_m=1.5)
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[50.0, 50.0]], bounds=(-10.0, 10.0, -10.0, 10.0))
    lane = np.array([[-5.0, 0.0], [5.0, 0.0]])
    planned = CoverageRaster(gm, Centred(fwd), 0.05)
    planned.stamp_path(lane)
    flown = CoverageRaster(gm, fwd, 0.05)
    flown.stamp_path(vehicle_path(lane, look_ahead(fwd), spacing=0.05))
    assert np.abs(flown.coverage - planned.coverage).sum() < 0.02 * planned.coverage.sum()
    naive = CoverageRaster(gm, fwd, 0.05)
    naive.stamp_path(lane)
    assert np.abs(naive.coverage - planned.coverage).sum() > 0.1 * planned.coverage.sum()


def test_vehicle_path_refuses_bad_input():
    with pytest.raises(ValueError, match="look-ahead"):
        vehicle_path(np.zeros((2, 2)), -1.0)
    with pytest.raises(ValueError, match="finite"):
        vehicle_path(np.array([[0.0, np.nan], [1.0, 0.0]]), 1.0)
    assert np.allclose(vehicle_path(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.0, spacing=0.5), [[0, 0], [0.5, 0], [1, 0]])
