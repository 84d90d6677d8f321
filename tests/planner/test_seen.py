"""Issue 15: the coverage policies' "seen" tests on the share of one best look (``planner.seen``)."""

import dataclasses

import numpy as np
import pytest

from companion.config import PlannerConfig
from companion.maps import GaussianMixture
from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.residual import CoverageField
from companion.planner.revisit import RevisitPolicy
from companion.planner.seen import SeenShare
from companion.planner.waypoints import WaypointGenerator
from companion.sensor import Detection, Disc, RangeSensor
from testkit.bench.coverage import draw_path

BOUNDS = (-10.0, 10.0, -10.0, 10.0)


def test_seen_share_is_the_passes_probability_over_one_best_look():
    weak = RangeSensor(1.0, 2.0, Detection(p_max=0.4), altitude_m=1.0)
    field = CoverageField(BOUNDS, weak)
    field.add_segment(np.array([-5.0, 0.0]), np.array([5.0, 0.0]))
    field.commit()
    share = SeenShare(field)
    assert field.peak == pytest.approx(0.4, abs=1e-6)
    p = float(field.evaluate(np.array([0.0, 0.0])))
    assert p == pytest.approx(0.4, abs=0.01)  # one pass: P = p, under the 1/2 of "seen"
    assert float(share.evaluate(np.array([0.0, 0.0]))) == pytest.approx(p / 0.4)
    assert share.segments_committed == field.segments_committed and share.pending == 0
    disc = CoverageField(BOUNDS, Disc(1.0))  # best looks: the field is already a share
    assert SeenShare(disc).scale == 1.0


def test_share_stops_the_weak_sensors_respirals_and_bad_modes_are_refused():
    """A weak gas sensor (p = 0.4) over one tall peak: read absolutely, ground flown once is
    never "seen" and the planner keeps spiralling around the peak; read as a share it moves on
    to the small peak after its passes there."""
    gm = GaussianMixture.from_std([0.8, 0.2], [[0.0, 0.0], [6.0, 6.0]], [[1.5, 1.5], [1.5, 1.5]], bounds=BOUNDS)
    weak = RangeSensor(1.0, 2.0, Detection(p_max=0.4), altitude_m=1.0)
    centres = {}
    for seen in ("absolute", "share"):
        gen = WaypointGenerator(gm, dataclasses.replace(PlannerConfig(), mode="coverage"), start=(0.0, -6.0),
                                footprint=weak, policy=RevisitPolicy(seen=seen))
        draw_path(gen, 80.0)
        centres[seen] = gen.spiral_centres()
    near_small = lambda c: int(np.sum(np.hypot(*(c - [6.0, 6.0]).T) < 2.0))  # noqa: E731
    assert near_small(centres["share"]) >= 1 and near_small(centres["absolute"]) == 0
    with pytest.raises(ValueError, match="seen"):
        CoveragePolicy(seen="maybe")
