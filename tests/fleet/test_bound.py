"""The bench's bounds (issue 18, third pass): what any allocation could reach from the start."""

import math

import numpy as np

from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from testkit.bench.fleet_bound import (chunk_gains, cut_path, greedy_plans, mass_rate_bound, sequential_greedy,
                                       split_bound, time_to_score)


def test_split_bound_of_a_straight_path():
    path = np.stack([np.linspace(0.0, 10.0, 101), np.zeros(101)], -1)
    # one member at the path's start flies all of it
    assert abs(split_bound(path, [[0.0, 0.0]]) - 10.0) < 0.06
    # two at its start: the second's transit to its piece is as long as the first piece (no gain)
    assert abs(split_bound(path, [[0.0, 0.0], [0.0, 0.0]]) - 10.0) < 0.06
    # one at each end: tau with tau + (2 tau - 10) = 10, i.e. 20 / 3 (pieces are flown forward)
    assert abs(split_bound(path, [[0.0, 0.0], [10.0, 0.0]]) - 20.0 / 3.0) < 0.06


def test_chunks_and_their_gains():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 2.0]], bounds=(-10, 10, -10, 10))
    path = np.stack([np.linspace(-8.0, 8.0, 161), np.zeros(161)], -1)
    chunks = cut_path(path, 4.0)
    assert len(chunks) == 4 and all(np.allclose(a[-1], b[0]) for a, b in zip(chunks[:-1], chunks[1:]))
    g = chunk_gains(gm, 1.0, chunks)
    assert g[1] > g[0] and g[1] > g[2] > g[3]  # the middle is rich (the second half less the first's rim)
    # flown back over, a chunk adds nothing
    assert chunk_gains(gm, 1.0, [chunks[1], chunks[1][::-1]])[1] == 0.0
    # two members at the two ends take the chunks nearest to them first
    plans = sequential_greedy(chunks, g, [[-8.0, 0.0], [8.0, 0.0]])
    assert np.allclose(plans[0][0][0], [-8.0, 0.0]) or np.allclose(plans[0][0][0], chunks[1][0])
    assert sum(len(p) for p in plans) == 4


def test_the_lower_bound_is_below_what_a_flight_reaches():
    gm = GaussianMixture.from_std([0.5, 0.5], [[-5.0, -5.0], [5.0, 5.0]], [[2.0, 2.0], [2.0, 2.0]],
                                  bounds=(-10, 10, -10, 10))
    path = np.stack([np.linspace(-8.0, 8.0, 321), np.linspace(-8.0, 8.0, 321)], -1)
    starts = [[-8.0, -8.0], [8.0, 8.0]]
    plans = greedy_plans(gm, 1.0, path, starts, chunk_m=2.0)
    score = 0.2
    t = time_to_score(lambda: CoverageRaster(gm, 1.0), plans, 1.0, score, 60.0)
    lb = mass_rate_bound(CoverageRaster(gm, 1.0), starts, 1.0, score, 60.0)
    assert math.isfinite(t) and 0.0 < lb <= t
    # one member from one corner is slower than two, and the bound says so too
    lb1 = mass_rate_bound(CoverageRaster(gm, 1.0), starts[:1], 1.0, score, 60.0)
    assert lb1 > lb
    assert mass_rate_bound(CoverageRaster(gm, 1.0), starts, 1.0, 1.01, 60.0) == math.inf
