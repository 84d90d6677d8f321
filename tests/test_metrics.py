"""Surveillance score (SPEC §1), its upper bound and the tracking figures."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture, GridMap
from companion.evaluation.metrics import (
    CoverageRaster,
    mission_scores,
    polyline_length,
    resample_polyline,
    score_curve,
    surveillance_score,
    tracking_max,
    tracking_rmse,
    tracking_summary,
    trajectory_score,
    truncate_polyline,
    upper_bound,
)

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
AREA = 400.0


@pytest.fixture
def uniform():
    return GridMap(np.ones((21, 21)), (BOUNDS[0], BOUNDS[2]), 1.0)


@pytest.fixture
def mixture():
    return GaussianMixture.from_std([0.6, 0.4], [[3.0, -2.0], [-4.0, 5.0]], [[1.0, 2.0], [2.0, 1.5]], BOUNDS)


@pytest.mark.parametrize("r", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("centre", [(0.0, 0.0), (0.13, -0.37), (3.31, 2.77)])
def test_single_disc_on_uniform_map_is_its_area(uniform, r, centre):
    score = surveillance_score(uniform, [centre], r)
    assert score == pytest.approx(math.pi * r * r / AREA, rel=0.02)


def test_raster_cells_are_at_most_r_over_5(uniform):
    raster = CoverageRaster(uniform, 1.0)
    assert raster.cell_north <= 0.2 + 1e-12 and raster.cell_east <= 0.2 + 1e-12
    assert raster.total_mass == pytest.approx(AREA, rel=1e-9)
    with pytest.raises(ValueError, match="r/5"):
        CoverageRaster(uniform, 1.0, cell=0.3)


def test_union_counts_an_area_once(mixture):
    once = surveillance_score(mixture, [(3.0, -2.0)], 1.0)
    twice = surveillance_score(mixture, [(3.0, -2.0), (3.0, -2.0)], 1.0)
    assert twice == once
    near = surveillance_score(mixture, [(3.0, -2.0), (3.2, -2.0)], 1.0)
    far = surveillance_score(mixture, [(3.0, -2.0), (3.0, 0.5)], 1.0)
    assert once < near < 2 * once and far == pytest.approx(once + surveillance_score(mixture, [(3.0, 0.5)], 1.0), rel=1e-9)


def test_straight_sweep_on_uniform_map(uniform):
    score = trajectory_score(uniform, [(-5.0, 0.0), (5.0, 0.0)], 1.0)
    assert score == pytest.approx((2 * 1.0 * 10.0 + math.pi) / AREA, rel=0.01)


def test_trajectory_is_densified(mixture):
    sparse = [(-8.0, -8.0), (8.0, 8.0)]
    dense = np.linspace(sparse[0], sparse[1], 2001)
    assert trajectory_score(mixture, sparse, 1.0) == pytest.approx(trajectory_score(mixture, dense, 1.0), rel=1e-6)
    # the waypoint-disc score of the two ends is far below
    assert surveillance_score(mixture, sparse, 1.0) < 0.2 * trajectory_score(mixture, sparse, 1.0)


def test_score_curve_monotone_and_in_unit_interval(mixture):
    rng = np.random.default_rng(3)
    path = np.cumsum(rng.normal(0, 1.0, (300, 2)), axis=0).clip(-10, 10)
    lengths = np.linspace(0, polyline_length(path) * 1.2, 40)
    curve = score_curve(mixture, path, 1.0, lengths)
    assert np.all(np.diff(curve) >= 0)
    assert 0 < curve[0] and curve[-1] <= 1
    assert curve[-1] == pytest.approx(trajectory_score(mixture, path, 1.0), abs=1e-12)
    # evaluated out of order: the same values
    perm = rng.permutation(len(lengths))
    assert np.allclose(score_curve(mixture, path, 1.0, lengths[perm]), curve[perm])
    # the curve at l is the score of the first l metres
    l = lengths[17]
    assert curve[17] == pytest.approx(trajectory_score(mixture, truncate_polyline(path, l), 1.0), abs=2e-3)


def test_upper_bound(uniform, mixture):
    # on a uniform map the bound is the swept area over the map area
    assert upper_bound(uniform, 10.0, 1.0) == pytest.approx((20 + math.pi) / AREA, rel=1e-9)
    # = 1 once the swept area can hold the whole map
    assert upper_bound(mixture, AREA / 2.0, 1.0) == 1.0
    ub = upper_bound(mixture, np.array([0.0, 5.0, 20.0, 80.0]), 1.0)
    assert np.all(np.diff(ub) > 0) and ub[0] > 0
    # above the score of a straight sweep through the densest point
    path = [(3.0, -6.0), (3.0, 2.0)]
    assert upper_bound(mixture, 8.0, 1.0) > trajectory_score(mixture, path, 1.0)


def test_mission_scores_reset_the_union(mixture):
    path = [(3.0, -6.0), (3.0, 2.0)]
    shifted = GaussianMixture(mixture.weights, mixture.means + [0.0, 1.0], mixture.covariances, BOUNDS)
    scores = mission_scores([(mixture, path), (shifted, path)], 1.0)
    assert scores[0] == pytest.approx(trajectory_score(mixture, path, 1.0))
    assert scores[1] == pytest.approx(trajectory_score(shifted, path, 1.0))


def test_polyline_helpers():
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    assert polyline_length(path) == 7.0
    pts, s = resample_polyline(path, 0.5)
    assert len(pts) == 15 and s[-1] == 7.0 and np.allclose(np.diff(s), 0.5)
    assert np.allclose(truncate_polyline(path, 5.0), [[0, 0], [3, 0], [3, 2]])
    with pytest.raises(ValueError):
        polyline_length([[0.0, np.nan], [1.0, 1.0]])


def test_tracking_figures():
    e = np.array([[3.0, 4.0], [0.0, 0.0], [np.nan, 0.0], [0.0, 5.0]])
    assert tracking_rmse(e) == pytest.approx(math.sqrt(50.0 / 3.0))
    assert tracking_max(e) == 5.0
    s = tracking_summary(e)
    assert s["samples"] == 3 and s["dropped"] == 1 and s["mean"] == pytest.approx(10.0 / 3.0)
    assert tracking_rmse([-1.0, 1.0]) == 1.0
