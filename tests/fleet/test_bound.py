"""The bench's bounds (issue 18, third pass): what any allocation could reach from the start."""

import math

import numpy as np

from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from testkit.bench.fleet_bound import (chunk_gains, cut_path, greedy_plans, lane_greedy, mass_rate_bound, reach_bound,
                                       rich_lanes, sequential_greedy, split_bound, time_to_score)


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


def test_the_reach_bound_counts_the_transit_to_far_mass():
    # the mass 12 m from the start: the reach bound lets the member sweep a cell only once it can
    # be there, and then at the swath's rate; the mass-rate bound lets it sweep the richest area
    # anywhere within reach by t, as if all of it had been there from the start
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=(-16, 16, -16, 16))
    starts = [[-12.0, 0.0]]
    score = 0.6
    lb = mass_rate_bound(CoverageRaster(gm, 1.0), starts, 1.0, score, 200.0)
    rb = reach_bound(CoverageRaster(gm, 1.0), starts, 1.0, score, 200.0)
    r = CoverageRaster(gm, 1.0)
    rim = r.radius + math.sqrt(r.cell_area)
    big = 3.0 * math.sqrt(-2.0 * math.log(0.4))  # 60 % of the mass is within this of the peak
    sweep = (math.pi * big ** 2 - math.pi * rim ** 2) / (2.0 * rim)  # its area at the swath's rate
    assert rb > lb + 4.0  # (measured 25.0 s against 19.7 s)
    assert rb >= sweep and rb >= 12.0 - big - rim
    # and it is still a lower bound: a member flying lanes over the peak takes longer
    plans = greedy_plans(gm, 1.0, rich_lanes(gm, 1.0, 0.2 * float(gm.value(np.array([0.0, 0.0]))), 1), starts)
    t = time_to_score(lambda: CoverageRaster(gm, 1.0), plans, 1.0, score, 200.0)
    assert math.isfinite(t) and rb <= t
    assert reach_bound(CoverageRaster(gm, 1.0), starts, 1.0, 1.01, 200.0) == math.inf


def test_the_reach_bound_equals_the_mass_rate_bound_when_the_mass_is_at_the_start():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=(-10, 10, -10, 10))
    starts = [[0.0, 0.0]]
    lb = mass_rate_bound(CoverageRaster(gm, 1.0), starts, 1.0, 0.3, 120.0)
    rb = reach_bound(CoverageRaster(gm, 1.0), starts, 1.0, 0.3, 120.0)
    assert abs(rb - lb) <= 0.02 * lb + 0.5  # (one reach step of 0.5 s)


def test_rich_lanes_fly_only_over_the_rich_cells_lane_after_lane():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=(-10, 10, -10, 10))
    th = 0.5 * float(gm.value(np.array([0.0, 0.0])))
    path = rich_lanes(gm, 1.0, th, axis=1)
    assert len(path) >= 4 and len(path) % 2 == 0  # one run (two ends) per lane
    assert np.all(np.asarray(gm.value(path)) >= th)
    lanes = path[::2, 0]
    assert np.allclose(np.diff(lanes), 1.8)  # lanes 2 r x 0.9 apart, north after north
    d = path[1::2, 1] - path[::2, 1]
    assert np.all(d[::2] > 0) and np.all(d[1::2] < 0)  # east, then west: a serpentine
    # the rich region is the disc of value >= th: the middle lane is its diameter
    half = 3.0 * math.sqrt(2.0 * math.log(2.0))
    mid = np.argmin(np.abs(lanes))
    assert abs(abs(d[mid]) - 2.0 * math.sqrt(half ** 2 - lanes[mid] ** 2)) < 0.45


def test_the_lane_oracle_reaches_the_score_and_a_bigger_fleet_sooner():
    gm = GaussianMixture.from_std([0.5, 0.5], [[-5.0, -5.0], [5.0, 5.0]], [[2.0, 2.0], [2.0, 2.0]],
                                  bounds=(-10, 10, -10, 10))
    t1, q1, _ = lane_greedy(lambda: CoverageRaster(gm, 1.0), gm, 1.0, [[0.0, 0.0]], 1.0, 0.3, 200.0)
    t3, _, _ = lane_greedy(lambda: CoverageRaster(gm, 1.0), gm, 1.0, [[0.0, 0.0]] * 3, 1.0, 0.3, 200.0)
    assert math.isfinite(t1) and q1 in (0.1, 0.2, 0.3)
    assert t3 < 0.75 * t1
    assert t3 >= reach_bound(CoverageRaster(gm, 1.0), [[0.0, 0.0]] * 3, 1.0, 0.3, 200.0)
