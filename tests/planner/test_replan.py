"""Issue 12 items 2 and 3, planner part: a replan that respects the flight, coverage carried."""

import math
from dataclasses import replace

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner import WaypointGenerator
from companion.planner.lead_in import LeadIn, turn_angle
from companion.planner.settings import PlannerConfig

THESIS = PlannerConfig(mode="thesis")
COVERAGE = PlannerConfig(mode="coverage")
BOUNDS = (-15.0, 15.0, -15.0, 15.0)


def gaussian(n, e, s=1.5):
    return GaussianMixture.from_std([1.0], [[n, e]], [[s, s]], bounds=BOUNDS)


def turns(points):
    """Angles (deg) between consecutive segments of a polyline."""
    seg = np.diff(np.asarray(points, dtype=float), axis=0)
    return [math.degrees(turn_angle(a, b)) for a, b in zip(seg, seg[1:])]


def replan_behind(cfg, n=40):
    """Flying east through (0, 0) when the new map's peak lies behind, at (0, -6)."""
    gen = WaypointGenerator(gaussian(0.0, 8.0), cfg, start=(0.0, -3.0))
    for _ in range(3):
        gen.next_waypoint()
    committed = [(0.0, -2.0), (0.0, -1.0), (0.0, 0.0)]
    gen.update_map(gaussian(0.0, -6.0), committed=committed)
    wps = [gen.next_waypoint().xy for _ in range(n)]
    return committed, wps, gen


@pytest.mark.parametrize("cfg", [THESIS, COVERAGE], ids=["thesis", "coverage"])
def test_a_replan_behind_the_vehicle_turns_gradually(cfg):
    committed, wps, _ = replan_behind(cfg)
    path = committed[-2:] + wps
    angles = turns(path)
    limit = cfg.replan_max_turn_deg
    # the lead-in: from the committed heading (east) round to the new peak (west), <= 45 deg a step
    k = next(i for i, w in enumerate(wps) if w[1] < -1.5)  # first waypoint well on its way west
    assert k >= 3  # it took a few waypoints to turn round
    assert max(angles[: k + 1]) <= limit + 1e-6
    assert angles[0] <= limit + 1e-6  # the first new segment continues the committed one
    assert np.hypot(*(wps[0] - committed[-1])) <= cfg.waypoint_spacing_m + 1e-9
    # the plan is not lost: it reaches the new peak
    assert min(np.hypot(w[0], w[1] + 6.0) for w in wps) < 1.0


def test_without_the_limit_the_replan_reverses():
    cfg = replace(THESIS, replan_max_turn_deg=180.0)
    committed, wps, _ = replan_behind(cfg)
    assert turns(committed[-2:] + wps[:1])[0] > 135.0


def test_the_new_union_starts_at_the_last_committed_point():
    committed, _, gen = replan_behind(THESIS, n=1)
    assert np.array_equal(gen.covered_waypoints()[0], committed[-1])  # eq. 1.4


def test_committed_must_be_finite():
    gen = WaypointGenerator(gaussian(0.0, 0.0), THESIS, start=(0.0, -3.0))
    gen.next_waypoint()
    with pytest.raises(ValueError, match="committed"):
        gen.update_map(gaussian(1.0, 1.0), committed=[(0.0, float("nan"))])


def test_lead_in_turns_by_the_limit_toward_the_target():
    lead = LeadIn([0.0, 1.0], math.radians(45.0), 1.0)  # heading east
    last = np.zeros(2)
    p = lead.propose(last, np.array([0.0, -5.0]))  # target due west
    assert p is not None and math.degrees(turn_angle([0.0, 1.0], p - last)) == pytest.approx(45.0)
    lead.flew(last, p)
    # the goal heading is fixed at the first proposal (due west): it keeps turning toward it,
    # whatever the plan's next point is, until aligned
    for _ in range(3):
        q = lead.propose(p, p + lead.heading * 3.0)
        assert q is not None and math.degrees(turn_angle(lead.heading, q - p)) == pytest.approx(45.0)
        lead.flew(p, q)
        p = q
    assert lead.propose(p, p + lead.heading * 3.0) is None and not lead.active  # aligned: over
    assert lead.turned == 4
    assert np.allclose(lead.heading, [0.0, -1.0])


# -- coverage carried across maps ----------------------------------------------------------
def flown_on(umap, n=150):
    gen = WaypointGenerator(umap, COVERAGE, start=(0.5, 0.5))
    for _ in range(n):
        gen.next_waypoint()
    gen.field.commit()
    return gen


def test_coverage_stays_seen_on_a_new_map():
    gen = flown_on(gaussian(0.0, 0.0))
    x = np.array([0.5, 0.5])  # swept: the start of the flight
    new = gaussian(1.0, 0.0, 3.0)
    assert gen.field.evaluate(x) == pytest.approx(1.0)
    gen.update_map(new)
    assert gen.surface.value(x) < 0.05 * new.value(x)  # still seen on the new map


def test_reset_coverage_forgets_it():
    gen = flown_on(gaussian(0.0, 0.0))
    x = np.array([0.5, 0.5])
    new = gaussian(1.0, 0.0, 3.0)
    gen.update_map(new, reset_coverage=True)
    assert gen.surface.value(x) == pytest.approx(new.value(x))


def test_a_changed_region_is_unseen_again():
    gen = flown_on(gaussian(0.0, 0.0))
    new = gaussian(1.0, 0.0, 3.0)
    covered = [p for p in ([0.5, 0.5], [-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5])]
    assert all(gen.field.evaluate(np.array(p)) > 0.99 for p in covered)
    gen.update_map(new, changed=lambda pts: pts[..., 0] > 0.0)  # the map changed north of 0
    for p in covered:
        c = float(gen.field.evaluate(np.array(p)))
        # nodes north of 0 were reset (the smooth field blends a cell either side of the line)
        assert (c < 0.9) if p[0] > 0 else (c > 0.3)


def test_carried_coverage_keeps_the_plan_off_ground_it_has_seen():
    """Re-publishing the same map: with the coverage carried the generator never spirals the
    peak it has just surveyed again; forgetting it (reset_coverage), it does at once."""
    umap = GaussianMixture.from_std([1.0, 0.6], [[0.0, 0.0], [8.0, 8.0]], [[1.5, 1.5], [1.5, 1.5]], bounds=BOUNDS)
    again = {}
    for reset in (False, True):
        gen = WaypointGenerator(umap, COVERAGE, start=(-2.0, -2.0))
        spiralled = False
        while not (spiralled and gen.state in ("GLOBAL", "LOCAL")):  # fly the first spiral out
            spiralled |= gen.next_waypoint().state == "SPIRAL"
        first = gen.spiral_centres()[0]
        gen.update_map(umap, reset_coverage=reset)
        for _ in range(300):
            gen.next_waypoint()
        centres = gen.spiral_centres()
        again[reset] = bool(len(centres)) and float(np.min(np.hypot(*(centres - first).T))) < 1.0
    assert again == {True: True, False: False}


def test_a_field_of_other_bounds_is_projected():
    from companion.planner.residual import CoverageField

    old = CoverageField((-10, 10, -10, 10), 1.0)
    old.add_segment([0.0, -5.0], [0.0, 5.0])
    old.commit()
    new = CoverageField((-4, 12, -6, 6), 1.0)
    new.carry_from(old)
    assert new.evaluate(np.array([0.0, 0.0])) > 0.99 and new.evaluate(np.array([0.0, 4.0])) > 0.99
    assert new.evaluate(np.array([5.0, 0.0])) < 0.01
