"""Baselines flown over the same map from the same start: lawnmower, greedy, SMC ergodic."""

import numpy as np
import pytest

from companion.evaluation.baselines import ergodic, ergodic_run, greedy, lawnmower, lawnmower_length, random_walk
from companion.maps import GaussianMixture, GridMap, random_mixture
from companion.evaluation.metrics import (
    polyline_length,
    score_curve,
    trajectory_score,
    upper_bound,
)

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
R = 1.0


@pytest.fixture(scope="module")
def mixture():
    gm = random_mixture(8, np.random.default_rng(7), mean_range=(-7.0, 7.0), var_range=(1.0, 6.0))
    return GaussianMixture(gm.weights, gm.means, gm.covariances, BOUNDS)


@pytest.fixture(scope="module")
def uniform():
    return GridMap(np.ones((21, 21)), (BOUNDS[0], BOUNDS[2]), 1.0)


def _inside(path, bounds=BOUNDS, tol=1e-9):
    return (
        np.all(path[:, 0] >= bounds[0] - tol)
        and np.all(path[:, 0] <= bounds[1] + tol)
        and np.all(path[:, 1] >= bounds[2] - tol)
        and np.all(path[:, 1] <= bounds[3] + tol)
    )


def test_lawnmower_lanes_are_2r_apart_and_cover_a_uniform_map(uniform):
    path = lawnmower(BOUNDS, (0.0, 0.0), R)
    steps = np.diff(path, axis=0)
    along = np.abs(steps[:, 1]) < 1e-9  # samples on a north-running lane
    lanes = np.unique(np.round(path[1:][along, 1], 6))
    assert np.allclose(np.diff(lanes), 2 * R)
    assert lanes[0] == pytest.approx(BOUNDS[2] + R) and lanes[-1] == pytest.approx(BOUNDS[3] - R)
    assert trajectory_score(uniform, path, R) > 0.998
    assert polyline_length(path) == pytest.approx(lawnmower_length(BOUNDS, (0.0, 0.0), R), rel=1e-3)
    assert np.max(np.hypot(*steps.T)) <= 0.1 + 1e-9


def test_lawnmower_starts_at_the_nearest_corner_and_counts_the_transit():
    path = lawnmower(BOUNDS, (8.5, -8.0), R)
    assert np.allclose(path[0], (8.5, -8.0))
    corner = (10.0, -9.0)  # lanes run north, edge to edge, the first one r in from the east edge
    first = path[np.argmin(np.hypot(*(path[:40] - corner).T))]
    assert np.hypot(*(first - corner)) < 1e-9
    far = lawnmower_length(BOUNDS, (30.0, 30.0), R)
    near = lawnmower_length(BOUNDS, (10.0, 9.0), R)
    assert far == pytest.approx(near + np.hypot(20.0, 21.0), rel=1e-9)


@pytest.mark.parametrize("budget", [0.0, 7.3, 60.0])
def test_lawnmower_respects_the_budget(budget):
    path = lawnmower(BOUNDS, (0.0, 0.0), R, budget=budget)
    assert polyline_length(path) == pytest.approx(budget, abs=1e-6)


@pytest.mark.parametrize("planner", ["greedy", "ergodic"])
def test_greedy_and_ergodic_stay_inside_respect_budget_and_beat_a_random_walk(mixture, planner):
    budget = 60.0
    start = (-9.0, 9.5)
    fly = greedy if planner == "greedy" else ergodic
    path = fly(mixture, start, R, budget)
    assert np.allclose(path[0], start)
    assert _inside(path)
    assert polyline_length(path) <= budget + 1e-6
    assert polyline_length(path) >= 0.97 * budget
    assert np.max(np.hypot(*np.diff(path, axis=0).T)) <= 0.1 + 1e-9
    score = trajectory_score(mixture, path, R)
    walks = [trajectory_score(mixture, random_walk(BOUNDS, start, budget, np.random.default_rng(s)), R) for s in range(5)]
    assert score > max(walks)
    # deterministic
    assert np.array_equal(path, fly(mixture, start, R, budget))


def test_upper_bound_is_above_every_baseline(mixture):
    start = (2.0, -3.0)
    full = lawnmower_length(BOUNDS, start, R)
    lengths = np.array([0.1, 0.25, 0.5, 1.0]) * full
    ub = upper_bound(mixture, lengths, R)
    assert ub[-1] == 1.0
    for path in (
        lawnmower(BOUNDS, start, R),
        greedy(mixture, start, R, full),
        ergodic(mixture, start, R, full),
    ):
        assert np.all(score_curve(mixture, path, R, lengths) <= ub + 1e-9)


def test_smc_ergodic_metric_decreases(mixture):
    run = ergodic_run(mixture, (0.0, 0.0), R, 200.0)
    phi = run.metric
    checkpoints = phi[[100, 250, 500, 1000, 2000]]  # after 10, 25, 50, 100, 200 m
    assert np.all(np.diff(checkpoints) < 0)
    assert phi[-1] < 0.1 * phi[100]


def test_greedy_heads_for_uncovered_mass():
    gm = GaussianMixture.from_std([1.0], [[5.0, 5.0]], [[1.5, 1.5]], BOUNDS)
    path = greedy(gm, (-8.0, -8.0), R, 40.0)
    # reaches the peak, then works around it instead of sitting on it
    d = np.hypot(*(path - (5.0, 5.0)).T)
    arrive = int(np.argmax(d < R))
    assert arrive > 0
    assert trajectory_score(gm, path, R) > 0.8 * upper_bound(gm, polyline_length(path) - arrive * 0.1, R)


def test_coverage_benchmark_runs_end_to_end(tmp_path, capsys):
    import argparse

    from testkit.bench import coverage

    parser = argparse.ArgumentParser()
    coverage.add_arguments(parser)
    args = parser.parse_args(["--maps", "1", "--starts", "1", "--out", str(tmp_path)])
    assert coverage.main(args) == 0
    printed = capsys.readouterr().out
    for word in ("thesis", "coverage", "lawnmower", "greedy", "ergodic", "upper bound", "Goals"):
        assert word in printed
    assert (tmp_path / "coverage.png").stat().st_size > 10_000
    rows = (tmp_path / "coverage.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 4 * 6  # six_near + one protocol map, 4 budgets, 6 rows
    # the upper bound holds for every method at every budget
    import csv

    table = list(csv.DictReader(rows))
    for r in table:
        ub = next(
            float(u["score"])
            for u in table
            if u["method"] == "upper bound" and u["map"] == r["map"] and u["budget_pct"] == r["budget_pct"]
        )
        assert float(r["score"]) <= ub + 1e-6
