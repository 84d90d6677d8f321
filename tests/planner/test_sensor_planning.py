"""Issue 15: the planner with a sensor model: detection probabilities in the residual map,
the footprint of the pose flown, and ring spacing from the footprint's width."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner import WaypointGenerator
from companion.planner.residual import CoverageField
from companion.sensor import Camera, Detection, Disc, RangeSensor

BOUNDS = (-10.0, 10.0, -10.0, 10.0)


def test_residual_holds_the_detection_probability_of_the_look_as_a_share_of_the_best():
    """``looks: best``: p = 0.6 / (1 + (R / 2)^2) at 2 m: 0.3 below the camera (the best look,
    ``peak``); at the rim 1.15 m across, R^2 = 4 + 1.33: p = 0.6 / 2.33 = 0.257, 0.857 of it."""
    cam = Camera(60, 45, 0.0, detection=Detection(p_max=0.6, half_range_m=2.0), altitude_m=2.0, looks="best")
    f = CoverageField(BOUNDS, cam, cell=0.05)
    assert f.peak == pytest.approx(0.3, rel=1e-3)
    f.add_segment([0.0, 0.0], [4.0, 0.0])
    f.commit()
    k = int(round((2.0 - f.origin[0]) / f.cell))
    row = f.raster[k] / 255.0
    east = f.origin[1] + f.cell * np.arange(f.shape[1])
    assert row[np.argmin(np.abs(east))] == pytest.approx(1.0, abs=1 / 255)
    rim = np.argmin(np.abs(east - 1.1))
    by_hand = (0.6 / (1 + (4 + 1.1**2) / 4)) / 0.3
    assert row[rim] == pytest.approx(by_hand, abs=1.5 / 255)
    assert f.value_at([2.0, 8.0]) == 0.0
    d = CoverageField(BOUNDS, Disc(1.0))
    d.add_segment([0.0, 0.0], [4.0, 0.0])
    d.commit()
    assert d.value_at([2.0, 0.0]) == pytest.approx(1.0)  # a disc: seen for sure


def test_observe_pose_marks_the_footprint_of_the_attitude_flown():
    """A body-fixed down camera (40 deg across) at 2 m rolled 30 deg right (right wing down) has
    its belly, and its camera, turned to the left (west when flying north): it sees the ground
    to the left and not what is to the right of the track."""
    cam = Camera(40, 30, 0.0, altitude_m=2.0)
    level, rolled = CoverageField(BOUNDS, cam, cell=0.1), CoverageField(BOUNDS, cam, cell=0.1)
    prev_l = prev_r = None
    for n in np.linspace(-3.0, 3.0, 13):
        prev_l = level.sweep_pose(prev_l, [n, 0.0, -2.0], [0.0, 0.0, 0.0], 1.0, cam)
        prev_r = rolled.sweep_pose(prev_r, [n, 0.0, -2.0], [math.radians(30), 0.0, 0.0], 1.0, cam)
    level.commit()
    rolled.commit()
    # level: east -0.73 .. 0.73 m seen; rolled: west 2 tan(10 deg) = 0.35 .. 2 tan(50 deg) = 2.38 m
    assert level.value_at([0.0, 0.0]) > 0.9 and level.value_at([0.0, -1.5]) < 0.1
    assert rolled.value_at([0.0, 0.6]) < 0.1 and rolled.value_at([0.0, 0.0]) < 0.1
    assert rolled.value_at([0.0, -1.5]) > 0.9


def test_observe_pose_above_a_range_sensors_ceiling_sees_nothing():
    rs = RangeSensor(1.0, max_altitude_m=2.0, altitude_m=1.0)
    f = CoverageField(BOUNDS, rs)
    prev = None
    for n in np.linspace(-3.0, 3.0, 13):
        prev = f.sweep_pose(prev, [n, 0.0, -5.0], [1.0, 0.0, 0.0, 0.0], 0.5, rs)
    prev = f.sweep_pose(prev, [0.0, 0.0, float("nan")], [1.0, 0.0, 0.0, 0.0], 0.5, rs)  # ignored
    f.commit()
    assert f.raster.sum() == 0 and f.segments_committed > 0


def test_generator_observe_pose_lowers_the_residual_where_it_flew():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=BOUNDS)
    cam = Camera(60, 45, 0.0, altitude_m=2.0)
    gen = WaypointGenerator(gm, None, (0.0, -8.0), footprint=cam)
    before = float(gen.surface.value(np.array([0.0, 0.0])))
    for e in np.linspace(-8.0, 8.0, 33):
        gen.observe_pose([0.0, e, -2.0], [1.0, 0.0, 0.0, 0.0], 0.5)
    gen._field.commit()
    assert float(gen.surface.value(np.array([0.0, 0.0]))) < 0.1 * before


def test_ring_spacing_is_the_footprint_width_at_the_altitude():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 2.0]], bounds=BOUNDS)
    for h in (1.0, 3.0):
        cam = Camera(60, 45, 0.0, altitude_m=h)
        gen = WaypointGenerator(gm, None, (0.5, 0.5), footprint=cam)
        spiral = None
        for _ in range(3000):
            gen.next_waypoint()
            if gen.spiral is not None:
                spiral = gen.spiral
                break
        assert spiral is not None
        assert spiral.radius_step == pytest.approx(2 * h * math.tan(math.radians(30)))
