"""Issue 12: after an update the plan chooses by residual mass per metre (``replan_choice``).

The score test is the issue's goal in miniature: after an update that moves the mass far
behind the vehicle, the flown path (the committed waypoints, then the new plan) covers at least
as much of the new map's residual as greedy and ergodic charged the same committed prefix and
flying their own paths for the rest of the same length. Every number is computed here from the
scenario (the baselines are run, the rasters stamped); none is copied from the planner.
"""

import math

import numpy as np
import pytest

from companion.evaluation.baselines import ergodic, greedy
from companion.evaluation.metrics import CoverageRaster, densify_polyline, polyline_length, truncate_polyline
from companion.maps import GaussianMixture
from companion.planner import WaypointGenerator
from companion.planner.lead_in import turn_angle
from companion.planner.replan_choice import path_rates, turn_limited_path
from companion.planner.residual import CoverageField, ResidualMap
from companion.planner.settings import PlannerConfig

COVERAGE = PlannerConfig(mode="coverage")
BOUNDS = (-15.0, 15.0, -15.0, 15.0)
R = COVERAGE.sensor_radius_m


def gaussian(n, e, s=1.5, w=1.0):
    return GaussianMixture.from_std([w], [[n, e]], [[s, s]], bounds=BOUNDS)


def gain(umap, before, path):
    """Covered-mass gain of ``path`` on ``umap`` over what ``before`` covered, as a share."""
    raster = CoverageRaster(umap, R)
    raster.stamp_path(densify_polyline(before, 0.1))
    c0 = raster.covered_mass()
    raster.stamp_path(densify_polyline(path, 0.1))
    return (raster.covered_mass() - c0) / raster.total_mass


def fly_update(new, length):
    """Flying east through (0, 0) over a peak ahead at (0, 8); ``new`` arrives with the last 3
    waypoints committed; returns (before, committed, the plan's path truncated so that the
    committed path plus the plan is ``length`` m long)."""
    gen = WaypointGenerator(gaussian(0.0, 8.0), COVERAGE, start=(0.0, -3.0))
    for _ in range(3):
        gen.next_waypoint()
    before = np.array([(0.0, -3.0), (0.0, -2.0)])
    committed = np.array([(0.0, -2.0), (0.0, -1.0), (0.0, 0.0)])
    gen.update_map(new, committed=[tuple(p) for p in committed])
    plan = [committed[-1]]
    for _ in range(400):
        plan.append(gen.next_waypoint().xy.copy())
        if polyline_length(np.vstack([committed, plan])) >= length:
            break
    rest = truncate_polyline(np.array(plan), length - polyline_length(committed))
    return before, committed, rest


def test_far_mass_behind_is_reached_and_scores_at_least_greedy_and_ergodic():
    new = gaussian(-2.0, -10.0)  # all the new mass 10 m behind the vehicle: the gradient here is ~0
    length = 25.0
    before, committed, rest = fly_update(new, length)
    flown = np.vstack([committed, rest[1:]])
    assert polyline_length(flown) == pytest.approx(length, abs=1e-6)
    assert min(np.hypot(*(rest - (-2.0, -10.0)).T)) < 1.0  # the plan gets to the mass
    budget = length - polyline_length(committed)
    prior = np.vstack([before, committed])
    g_path = np.vstack([committed, greedy(new, committed[-1], R, budget, prior=prior)])
    e_path = np.vstack([committed, ergodic(new, committed[-1], R, budget, prior=prior)])
    assert polyline_length(g_path) == pytest.approx(length, abs=1e-6)
    assert polyline_length(e_path) == pytest.approx(length, abs=1e-6)
    f, g, e = gain(new, before, flown), gain(new, before, g_path), gain(new, before, e_path)
    assert g > 0.3 and e > 0.3  # the baselines do get there: the comparison is not against nothing
    assert f >= g
    assert f >= e


def test_far_mass_behind_is_approached_by_a_turn_limited_path():
    before, committed, rest = fly_update(gaussian(-2.0, -10.0), 25.0)
    path = np.vstack([committed[-2:], rest[1:]])
    seg = np.diff(path, axis=0)
    seg = seg[np.hypot(*seg.T) > 1e-9]
    angles = [math.degrees(turn_angle(a, b)) for a, b in zip(seg, seg[1:])]  # angles[i]: at rest[i]
    dist = np.hypot(*(rest - (-2.0, -10.0)).T)
    k = int(np.argmax(dist < 1.5))  # the first waypoint at the mass
    assert k > 0 and dist[k] < 1.5
    assert max(angles[:k]) <= COVERAGE.replan_max_turn_deg + 1e-6  # no cusp on the way there
    # once turned, the path closes in on the mass every waypoint (a jump, not a wandering climb)
    d = dist[: k + 1]
    turned = next(i for i in range(1, len(d)) if d[i] < d[i - 1])
    assert turned <= math.ceil(180.0 / COVERAGE.replan_max_turn_deg)  # a U-turn at most
    assert np.all(np.diff(d[turned:]) < 0)


def test_turn_limited_path():
    x, heading, target = np.zeros(2), np.array([0.0, 1.0]), np.array([0.0, -6.0])  # straight behind
    path = turn_limited_path(x, heading, target, math.radians(45.0), 1.0, 1.0)
    assert np.allclose(path[-1], target)
    poly = np.vstack([[0.0, -1.0], x, path])
    seg = np.diff(poly, axis=0)
    angles = [math.degrees(turn_angle(a, b)) for a, b in zip(seg, seg[1:])]
    assert max(angles) <= 45.0 + 1e-6
    assert angles[0] == pytest.approx(45.0)  # the first waypoint turns at once, by the limit
    assert np.all(np.hypot(*seg[1:].T) <= 1.0 + 1e-9)
    # a target inside the turning circle cannot be lined up with
    assert turn_limited_path(x, heading, np.array([0.6, 0.0]), math.radians(45.0), 1.0, 1.0) is None
    # no limit: straight there
    straight = turn_limited_path(x, heading, target, math.pi, 1.0, 1.0)
    assert np.allclose(straight[:, 0], 0.0) and np.allclose(np.diff(straight[:, 1]), -1.0)


def test_path_rates_count_residual_mass_over_the_horizon():
    umap = gaussian(0.0, 4.0, s=1.0)
    field = CoverageField(BOUNDS, R)
    surface = ResidualMap(umap, field)
    x = np.zeros(2)
    toward = np.array([[0.0, k] for k in range(1, 5)], dtype=float)  # 4 m straight at the peak
    away = -toward
    long = np.array([[0.0, k] for k in range(1, 13)], dtype=float)  # through the peak, 12 m
    horizon = 4.0
    rates = path_rates(surface, x, [toward, away, long], 2.0 * R, horizon)
    # over the horizon the swath of "toward" holds most of the peak's half before it: check
    # against a fine numerical integral of the map over that swath
    n, e = np.meshgrid(np.linspace(-R, R, 81), np.linspace(0.0, 4.0, 161), indexing="ij")
    strip = float(np.asarray(umap.value(np.stack([n, e], -1))).mean()) * (2 * R) * 4.0
    assert rates[0] == pytest.approx(strip / horizon, rel=0.1)
    assert rates[1] < 0.01 * rates[0]
    assert rates[2] == pytest.approx(rates[0], rel=0.1)  # only its first 4 m count
    # covered ground holds no residual mass
    field.add_segment(np.array([0.0, 0.0]), np.array([0.0, 5.0]))
    field.commit()
    assert path_rates(surface, x, [toward], 2.0 * R, horizon)[0] < 0.1 * rates[0]


def test_lead_in_points_are_the_turned_waypoints_only():
    """Toward a target behind: 45 degree turns, ``step`` apart, until the target lies within
    45 degrees of the heading (then none more); a target ahead needs none; a target inside the
    turning circle still gets a turn (the fixed-goal lead-in) rather than nothing."""
    from companion.planner.replan_choice import lead_in_points

    turn = math.radians(45.0)
    pts = lead_in_points([0.0, 0.0], [0.0, 1.0], [0.0, -6.0], turn, 1.0)
    assert 2 <= len(pts) <= 4
    chords = np.diff(np.vstack([[0.0, 0.0], pts]), axis=0)
    assert np.allclose(np.hypot(*chords.T), 1.0)
    headings = np.vstack([[0.0, 1.0], chords])
    for a, b in zip(headings[:-1], headings[1:]):
        assert turn_angle(a, b) <= turn + 1e-9
    last_dir = [0.0, -6.0] - pts[-1]
    assert turn_angle(chords[-1], last_dir) <= turn + 1e-9  # lined up after the last one
    assert turn_angle(chords[-2] if len(chords) > 1 else [0.0, 1.0], [0.0, -6.0] - pts[-2]) > turn
    assert len(lead_in_points([0.0, 0.0], [0.0, 1.0], [0.5, 5.0], turn, 1.0)) == 0
    assert len(lead_in_points([0.0, 0.0], [0.0, 1.0], [0.0, -0.3], turn, 1.0)) >= 1


def test_path_rates_at_several_horizons_are_the_rates_at_each():
    """The robust choice scores every option at ``HORIZON_FRACTIONS`` of the horizon in one
    evaluation: each row is the rate at that horizon alone; a path toward the peak 6 m ahead
    sweeps more per metre over 8 m than over 4 (the peak lies beyond 4 m), one away from it
    sweeps little at both."""
    from companion.planner.replan_choice import HORIZON_FRACTIONS

    surface = ResidualMap(gaussian(0.0, 6.0, s=1.0), CoverageField(BOUNDS, R))
    x = np.zeros(2)
    toward = np.array([[0.0, k] for k in range(1, 9)], dtype=float)
    away = np.array([[-k, 0.0] for k in range(1, 9)], dtype=float)
    hs = 8.0 * np.asarray(HORIZON_FRACTIONS)
    assert len(hs) >= 2
    table = path_rates(surface, x, [toward, away], 2.0 * R, hs)
    assert table.shape == (len(hs), 2)
    for h, row in zip(hs, table):
        assert np.allclose(row, path_rates(surface, x, [toward, away], 2.0 * R, float(h)))
    assert table[0, 0] < 0.5 * table[-1, 0]  # the peak at 6 m: within the longer horizon only
    assert np.all(table[:, 1] < 0.2 * table[:, 0])
