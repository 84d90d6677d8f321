"""Issue 12: the after-update comparison of `companion bench updates` compares like with like."""

import numpy as np
import pytest

from companion.evaluation.baselines import ergodic, greedy
from companion.evaluation.metrics import CoverageRaster, densify_polyline, polyline_length
from companion.maps import GaussianMixture
from testkit.bench.updates import residual_gain, score_window

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
R = 1.0


def two_peaks():
    return GaussianMixture.from_std([1.0, 1.0], [[0.0, 0.0], [0.0, 6.0]], [[1.2, 1.2], [1.2, 1.2]], bounds=BOUNDS)


def test_residual_gain_counts_only_what_was_not_covered_before():
    umap = two_peaks()
    lane = densify_polyline(np.array([[-3.0, 0.0], [3.0, 0.0]]), 0.1)
    assert residual_gain(umap, R, lane, lane) == pytest.approx(0.0, abs=1e-12)
    fresh = residual_gain(umap, R, np.zeros((0, 2)), lane)
    r = CoverageRaster(umap, R)
    r.stamp_path(lane)
    assert fresh == pytest.approx(r.covered_fraction())


def test_a_baseline_flying_the_flown_path_scores_the_same():
    """The flown path is the prefix then the plan; a baseline is the prefix then its own path
    from the prefix's end: when the plan *is* greedy's path, the two scores are equal."""
    umap = two_peaks()
    before = densify_polyline(np.array([[-6.0, -6.0], [-3.0, -3.0]]), 0.1)
    prefix = densify_polyline(np.array([[-3.0, -3.0], [-2.0, -3.0], [-1.0, -3.0]]), 0.1)
    rest = greedy(umap, prefix[-1], R, 12.0, prior=np.vstack([before, prefix]))
    w = score_window(umap, R, before, prefix, rest)
    assert w["length_m"] == pytest.approx(polyline_length(prefix) + 12.0, abs=1e-6)
    assert w["prefix_m"] == pytest.approx(2.0, abs=1e-6)
    assert w["flown"] == pytest.approx(w["greedy"], rel=1e-9)
    assert w["flown"] > 0.05


def test_the_prior_steers_the_baselines_away_from_covered_ground():
    umap = two_peaks()
    start = np.array([0.0, 2.5])  # between the peaks, nearer the one at (0, 0)
    prior = densify_polyline(np.array([[-3.0, 0.0], [3.0, 0.0], [3.0, -1.0], [-3.0, -1.0]]), 0.1)  # (0, 0) seen
    assert np.hypot(*greedy(umap, start, R, 4.0)[-1]) < 0.5  # without the prior: onto the peak at (0, 0)
    assert np.hypot(*greedy(umap, start, R, 4.0, prior=prior)[-1]) > 1.5  # with it: not back over it
    start = np.array([0.0, 3.0])
    e = ergodic(umap, start, R, 20.0, prior=prior)
    assert np.mean(e[:, 1] > 3.0) > np.mean(ergodic(umap, start, R, 20.0)[:, 1] > 3.0)


@pytest.mark.parametrize("base", [greedy, ergodic])
def test_a_turn_limited_baseline_leaves_along_the_heading_and_turns_45_degrees_per_waypoint(base):
    """The mass is straight behind: free, the baseline reverses at once; turn-limited, its
    first 1 m waypoint is at most 45 degrees off the heading, the second at most 90 (45 per
    waypoint), and then it does turn around."""
    umap = GaussianMixture.from_std([1.0], [[0.0, -4.0]], [[1.2, 1.2]], bounds=BOUNDS)
    free = base(umap, [0.0, 0.0], R, 8.0)
    assert free[10, 1] < -0.9  # 1 m in: already 1 m west
    lim = base(umap, [0.0, 0.0], R, 8.0, heading=[0.0, 1.0], max_turn=np.radians(45.0), step=1.0)
    assert polyline_length(lim) == pytest.approx(8.0, abs=1e-6)
    for k in (1, 2):  # the k-th waypoint's chord: at most 45 k degrees off east, 1 m long
        chord = lim[10 * k] - lim[10 * (k - 1)]
        assert np.hypot(*chord) == pytest.approx(1.0, abs=1e-6)
        assert np.degrees(np.arccos(chord[1] / np.hypot(*chord))) <= 45.0 * k + 1e-6
    assert lim[10 * 2, 1] > 0.0  # 2 m in, still east of the start: not reversed at once
    assert lim[-1, 1] < -1.5  # and then it does head for the mass


def test_a_target_ahead_is_flown_as_without_the_limit():
    umap = GaussianMixture.from_std([1.0], [[0.0, 4.0]], [[1.2, 1.2]], bounds=BOUNDS)
    free = greedy(umap, [0.0, 0.0], R, 5.0)
    lim = greedy(umap, [0.0, 0.0], R, 5.0, heading=[0.0, 1.0], max_turn=np.radians(45.0), step=1.0)
    assert np.allclose(free, lim)


def test_the_turn_limit_refuses_a_bad_heading():
    with pytest.raises(ValueError, match="heading"):
        greedy(two_peaks(), [0.0, 0.0], R, 3.0, heading=[0.0, 0.0], max_turn=0.5)
    with pytest.raises(ValueError, match="max_turn"):
        ergodic(two_peaks(), [0.0, 0.0], R, 3.0, heading=[1.0, 0.0], max_turn=0.0)


def test_score_window_charges_the_baselines_the_prefix_heading():
    """A prefix flying east with the mass behind it: the free baselines reverse at its end,
    the turn-limited ones must turn around first, so they gain less over a short window."""
    umap = GaussianMixture.from_std([1.0], [[0.0, -3.0]], [[1.0, 1.0]], bounds=BOUNDS)
    before = densify_polyline(np.array([[0.0, -6.0], [0.0, -5.0]]), 0.1)[:0]
    prefix = densify_polyline(np.array([[0.0, -1.0], [0.0, 0.0]]), 0.1)
    rest = densify_polyline(np.array([[0.0, 0.0], [0.0, 3.0]]), 0.1)
    free = score_window(umap, R, before, prefix, rest)
    fair = score_window(umap, R, before, prefix, rest, max_turn=np.radians(45.0), step=1.0)
    assert fair["flown"] == free["flown"]
    assert fair["greedy"] < free["greedy"]
    assert fair["ergodic"] < free["ergodic"]


def test_near_ties_are_misses_by_a_hair_or_on_next_to_nothing():
    from testkit.bench.update_windows import near_tie

    assert not near_tie({"flown": 0.05, "greedy": 0.04, "ergodic": 0.05})  # met: no tie to report
    assert near_tie({"flown": 0.0495, "greedy": 0.05, "ergodic": 0.03})  # within 1 % of the best
    assert not near_tie({"flown": 0.048, "greedy": 0.05, "ergodic": 0.03})  # 4 % short
    assert near_tie({"flown": 0.001, "greedy": 0.004, "ergodic": 0.002})  # all under 0.5 % of the map
    assert not near_tie({"flown": 0.001, "greedy": 0.006, "ergodic": 0.002})
