"""Issue 15, altitude per peak in the score: a path with the altitude flown as a third column
is scored with the footprint seen from each point's altitude."""

import numpy as np
import pytest

from companion.evaluation.metrics import CoverageRaster, polyline_length, resample_polyline, truncate_polyline
from companion.maps import GaussianMixture
from companion.sensor import Camera, Detection

UMAP = GaussianMixture([1.0], [[0.0, 0.0]], [np.eye(2) * 4.0], (-8.0, 8.0, -8.0, 8.0))


def camera(h: float = 1.0) -> Camera:
    return Camera(60.0, 45.0, 0.0, False, Detection(p_max=1.0, half_range_m=3.0), altitude_m=h)


def test_a_level_path_at_the_sensor_altitude_scores_as_the_flat_path():
    path = np.array([[-6.0, 0.0], [6.0, 0.0], [6.0, 1.0], [-6.0, 1.0]])
    with_z = np.column_stack([path, np.full(len(path), 1.0)])
    flat = CoverageRaster(UMAP, camera(), 0.05).score_curve(path, [5.0, 25.0])
    level = CoverageRaster(UMAP, camera(), 0.05).score_curve(with_z, [5.0, 25.0])
    assert level == pytest.approx(flat, abs=1e-12)


def test_each_point_is_seen_from_its_altitude():
    """A straight pass along the peak's axis: from 3 m the swath is 2 tan 30 deg 3 = 3.46 m
    wide against 1.15 m from 1 m; half the path at each altitude scores between the two."""
    path = np.array([[-6.0, 0.0], [0.0, 0.0], [6.0, 0.0]])
    score = {}
    for name, z in {"low": [1.0, 1.0, 1.0], "high": [3.0, 3.0, 3.0], "both": [1.0, 1.0, 3.0]}.items():
        raster = CoverageRaster(UMAP, camera(), 0.05)
        raster.stamp_path(np.column_stack([path, z]))
        score[name] = raster.covered_fraction()
        if name == "high":
            i = np.argmin(np.abs(raster.north - 3.0))
            seen = raster.east[raster.coverage[i] > 0.05]
            assert seen.max() - seen.min() == pytest.approx(2 * np.tan(np.radians(30)) * 3.0, abs=0.15)
    assert score["low"] < score["both"] < score["high"]


def test_lengths_are_horizontal_and_the_altitude_is_interpolated():
    path = np.array([[0.0, 0.0, 1.0], [4.0, 0.0, 3.0]])
    assert polyline_length(path) == pytest.approx(4.0)
    pts, s = resample_polyline(path, 1.0)
    assert pts.shape == (5, 3) and pts[2, 2] == pytest.approx(2.0) and s[-1] == pytest.approx(4.0)
    assert truncate_polyline(path, 1.0)[-1] == pytest.approx([1.0, 0.0, 1.5])
    with pytest.raises(ValueError, match="altitudes"):
        polyline_length(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, -1.0]]))
