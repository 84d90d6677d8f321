"""Scale-aware planning (issue 19): the planner's metre lengths follow the sensor's swath and
the peak search the map's extent; the arena (2 m swath, 30 m maps) keeps the metre values."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner.peaks import length_scale, local_maxima
from companion.planner.settings import SCALED_LENGTHS, PlannerConfig, scale_lengths
from companion.planner.waypoints import WaypointGenerator


def test_reference_swath_and_fixed_mode_keep_the_metres():
    cfg = PlannerConfig()
    assert scale_lengths(cfg, 2.0) is cfg
    fixed = dataclasses.replace(cfg, length_scale="fixed")
    assert scale_lengths(fixed, 40.0) is fixed


def test_every_length_scales_with_the_swath():
    cfg = PlannerConfig()
    out = scale_lengths(cfg, 40.0)
    for key in SCALED_LENGTHS:
        assert getattr(out, key) == pytest.approx(20.0 * getattr(cfg, key)), key
    assert out.sensor_radius_m == cfg.sensor_radius_m and out.max_iter == cfg.max_iter
    with pytest.raises(ValueError, match="swath"):
        scale_lengths(cfg, 0.0)


def _field_map() -> GaussianMixture:
    return GaussianMixture.from_std([0.5, 0.3, 0.2], [[200.0, -150.0], [-250.0, 300.0], [50.0, 50.0]],
                                    [[60.0, 40.0], [80.0, 80.0], [50.0, 70.0]], (-500.0, 500.0, -500.0, 500.0))


def test_field_waypoints_are_spaced_by_the_footprint():
    """A 40 m footprint: waypoints up to 20 m apart (1 m at arena scale), not 1 m."""
    cfg = dataclasses.replace(PlannerConfig(), sensor_radius_m=20.0)
    gen = WaypointGenerator(_field_map(), cfg, start=(0.0, 0.0))
    assert gen.config.waypoint_spacing_m == pytest.approx(20.0)
    pts = np.array([gen.next_waypoint().xy for _ in range(200)])
    steps = np.hypot(*np.diff(pts, axis=0).T)
    steps = steps[steps > 0]
    assert steps.max() <= 20.0 + 1e-6
    assert np.median(steps) > 5.0  # not a 1 m staircase


def test_peak_search_scales_with_the_map():
    umap = _field_map()
    assert length_scale(umap) == pytest.approx(1000.0 / 30.0)
    pts, _ = local_maxima(umap)
    # the highest peak is the heaviest component's mean (the others are far away)
    assert math.hypot(*(pts[0] - [200.0, -150.0])) < 1.0
    small = GaussianMixture.from_std([1.0], [[1.0, 2.0]], [[1.0, 1.5]], (-10.0, 10.0, -10.0, 10.0))
    assert length_scale(small) == 1.0
