"""Issue 15: the score with a sensor model is the expected detected mass."""

import math

import numpy as np
import pytest

from companion.evaluation.metrics import CoverageRaster, path_headings, score_curve, trajectory_score
from companion.maps import GaussianMixture
from companion.sensor import Camera, Detection, Disc, RangeSensor, equal_area_disc

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
GM = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 2.0]], bounds=BOUNDS)


def test_camera_score_is_the_detection_probability_times_the_mass_under_its_swath():
    """A uniform p = 0.5 down camera 60 deg across at 2 m over a path east through the map's
    centre: the strip |north| <= 2 tan(30) seen with p = 0.5; by hand, with the map's N(0, 2^2)
    marginal across the strip, the score is 0.5 * (Phi(w/2/2) - Phi(-w/2/2)) times the share of
    the east marginal inside [-10, 10] (the path's ends see a little past them)."""
    cam = Camera(60, 45, 0.0, detection=Detection(p_max=0.5), altitude_m=2.0)
    path = np.array([[0.0, -12.0], [0.0, 12.0]])
    got = trajectory_score(GM, path, cam)
    half = 2.0 * math.tan(math.radians(30.0))
    strip = math.erf(half / 2.0 / math.sqrt(2.0))
    assert got == pytest.approx(0.5 * strip, rel=0.02)


def test_a_forward_camera_yawed_along_the_path_sees_ahead_not_abeam():
    """Flying north the yaw follows the path: the strip is the camera's across-track width, not
    its along-track length (which a yaw of 90 deg would give)."""
    cam = Camera(90, 20, 0.0, altitude_m=1.0)
    r = CoverageRaster(GM, cam)
    r.stamp_path(np.array([[-8.0, 0.0], [8.0, 0.0]]))
    seen_east = r.coverage[r.shape[0] // 2]
    width = (seen_east > 0.5).sum() * r.cell_east
    assert width == pytest.approx(2.0, abs=3 * r.cell_east)  # 2 h tan(45)


def test_stamp_poses_uses_the_attitude_flown():
    cam = Camera(60, 45, 0.0, altitude_m=2.0)
    level, tilted = CoverageRaster(GM, cam), CoverageRaster(GM, cam)
    pts = np.zeros((1, 2))
    level.stamp_poses(pts, 2.0, [[0.0, 0.0, 0.0]])
    tilted.stamp_poses(pts, 2.0, [[0.0, math.radians(40.0), 0.0]])  # nose up: the camera looks ahead
    assert level.covered_fraction() > 0 and tilted.covered_fraction() > 0
    cen = level.coverage, tilted.coverage
    i0, j0 = level.shape[0] // 2, level.shape[1] // 2
    assert cen[0][i0, j0] == 1.0 and cen[1][i0, j0] == 0.0
    with pytest.raises(ValueError):
        level.stamp_poses(pts, float("nan"), [[0.0, 0.0, 0.0]])


def test_speed_above_the_useful_speed_lowers_the_score():
    cam = Camera(60, 45, 0.0, detection=Detection(max_useful_speed=1.0), altitude_m=2.0)
    path = np.array([[0.0, -8.0], [0.0, 8.0]])
    slow = CoverageRaster(GM, cam, speed=1.0).score_curve(path, [100.0])[0]
    fast = CoverageRaster(GM, cam, speed=1.5).score_curve(path, [100.0])[0]
    assert fast == pytest.approx(0.5 * slow, rel=1e-6)


def test_range_sensor_score_and_the_equal_area_disc():
    rs = RangeSensor(1.0, max_altitude_m=2.0, detection=Detection(p_max=0.5), altitude_m=1.0)
    path = np.array([[0.0, -8.0], [0.0, 8.0]])
    assert trajectory_score(GM, path, rs) == pytest.approx(0.5 * trajectory_score(GM, path, Disc(1.0)), rel=1e-6)
    cam = Camera(60, 45, 0.0, altitude_m=2.0)
    assert equal_area_disc(cam).area == pytest.approx(cam.area)


def test_path_headings_and_disc_curve_unchanged():
    assert path_headings(np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])) == pytest.approx([math.pi / 2, 0.0, 0.0])
    path = np.array([[0.0, -8.0], [0.0, 8.0]])
    c = score_curve(GM, path, 1.0, [4.0, 16.0])
    assert c[0] < c[1] == pytest.approx(trajectory_score(GM, path, 1.0))
