"""Issue 15: with ``looks: passes`` the coverage planner flies another pass where it pays
(``companion.planner.revisit.RevisitPolicy``); with ``looks: best`` it never does."""

import dataclasses

import numpy as np

from companion.config import PlannerConfig
from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.revisit import MAX_PASSES, RevisitPolicy
from companion.planner.waypoints import WaypointGenerator
from companion.sensor import Detection, Disc, RangeSensor
from testkit.bench.coverage import draw_path

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
GM = GaussianMixture.from_std([0.8, 0.2], [[0.0, 0.0], [6.0, 6.0]], [[1.5, 1.5], [1.5, 1.5]], bounds=BOUNDS)


def _plan(sensor, budget=80.0):
    gen = WaypointGenerator(GM, dataclasses.replace(PlannerConfig(), mode="coverage"), start=(0.0, -6.0),
                            footprint=sensor)
    path, _ = draw_path(gen, budget)
    return gen, path


def test_a_weak_sensor_comes_back_over_the_richest_ground():
    """A gas sensor with p = 0.4 (r = 1 m): one pass over the tall peak leaves 0.6 of its mass,
    more than the small peak holds, so the passes planner spirals there again (2 to
    ``MAX_PASSES`` spirals centred within 1 m of it, detection there above 1 - 0.6^2); the
    best-look planner believes it done after one (1 spiral there). Scored with passes, coming
    back detects more in the same 80 m."""
    passes = RangeSensor(1.0, 2.0, Detection(p_max=0.4), altitude_m=1.0)
    best = RangeSensor(1.0, 2.0, Detection(p_max=0.4), altitude_m=1.0, looks="best")
    gp, pp = _plan(passes)
    gb, pb = _plan(best)
    assert isinstance(gp.policy, RevisitPolicy) and type(gb.policy) is CoveragePolicy
    at_peak = lambda gen: int(np.sum(np.hypot(*gen.spiral_centres().T) < 1.0))  # noqa: E731
    assert 2 <= at_peak(gp) <= MAX_PASSES and at_peak(gb) == 1
    assert gp.field.value_at([0.0, 0.0]) > 1 - 0.6**2
    score = lambda path: float(CoverageRaster(GM, passes).score_curve(path, np.array([80.0]))[0])  # noqa: E731
    assert score(pp) > score(pb)


def test_the_disc_keeps_the_coverage_policy():
    gen, _ = _plan(Disc(1.0), budget=5.0)
    assert type(gen.policy) is CoveragePolicy
