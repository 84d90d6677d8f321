"""Horizontal separation in the plan (issue 18, second pass): legs that would pass another member
are turned round it, for members in every altitude layer; an idle member (no task left in the
auction) still gets work."""

import dataclasses
import math

import numpy as np

from companion.fleet.separation import deconflict_step, segment_distances
from companion.fleet.settings import FleetConfig
from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from testkit.bench.fleet import bench_maps
from testkit.bench.fleet_sim import simulate, spread_starts

MAP = GaussianMixture.from_std(
    np.full(6, 1 / 6), [[-9.0, -9.0], [-9.0, 9.0], [9.0, -9.0], [9.0, 9.0], [0.0, 0.0], [0.0, -10.0]],
    np.full((6, 2), 1.5), bounds=(-14.0, 14.0, -14.0, 14.0))


def _fly(start, goal, others, clearance, steps=60, leg=0.5):
    """Legs of ``leg`` m from ``start`` toward ``goal`` through ``deconflict_step``."""
    path = [np.asarray(start, dtype=float)]
    goal = np.asarray(goal, dtype=float)
    for _ in range(steps):
        a = path[-1]
        d = goal - a
        n = math.hypot(*d)
        raw = goal if n <= leg else a + d * (leg / n)
        path.append(deconflict_step(a, raw, others, clearance))
    return np.array(path)


def test_a_leg_through_a_standing_member_goes_round_it():
    other = np.array([[0.0, 0.0]])
    path = _fly((-6.0, 0.2), (6.0, 0.2), other, 2.5)
    legs = [segment_distances(p, q, other)[0] for p, q in zip(path[:-1], path[1:])]
    assert min(legs) >= 2.5 - 1e-6  # never closer than the clearance, on any leg
    assert np.hypot(*(path[-1] - [6.0, 0.2])) < 0.5  # and it got past, to its goal
    # a clear leg is left as it is
    np.testing.assert_array_equal(deconflict_step((5.0, 5.0), (5.5, 5.0), other, 2.5), [5.5, 5.0])


def test_two_members_meeting_head_on_pass_each_other_apart():
    a, b = np.array([-6.0, 0.0]), np.array([6.0, 0.0])
    ga, gb = b.copy(), a.copy()
    closest = math.inf
    for _ in range(80):  # both move at once, each against the other's last position
        ra = ga if math.hypot(*(ga - a)) <= 0.4 else a + (ga - a) * 0.4 / math.hypot(*(ga - a))
        rb = gb if math.hypot(*(gb - b)) <= 0.4 else b + (gb - b) * 0.4 / math.hypot(*(gb - b))
        a, b = deconflict_step(a, ra, [b], 2.5), deconflict_step(b, rb, [a], 2.5)
        closest = min(closest, math.hypot(*(a - b)))
    assert closest >= 2.0
    assert math.hypot(*(a - ga)) < 1.0 and math.hypot(*(b - gb)) < 1.0


def test_crossing_members_keep_the_horizontal_minimum_in_every_layer_setting():
    # Five members on a bench map: without the horizontal barrier (minimum 0) they pass within
    # 1 m of each other; with it, never closer than the configured 2 m, with the default layers
    # (before this pass members of other layers flew over each other) and with one layer for all
    # (altitude_layer_m 0: the plan is then the only barrier).
    umap, s0 = bench_maps(2024, 4)[2]
    starts = spread_starts(s0, 5, umap.bounds)
    for layer in (2.0, 0.0):
        base = dataclasses.replace(FleetConfig(vehicle_id=1), altitude_layer_m=layer)
        off = simulate(umap, starts, t_end=60.0,
                       fleet_config=dataclasses.replace(base, min_separation_m=0.0, separation_buffer_m=0.0))
        assert off.min_horizontal_m < 1.0, layer  # the members' plans do cross here
        res = simulate(umap, starts, t_end=60.0, fleet_config=base)
        assert res.min_horizontal_m >= base.min_separation_m, (layer, res.min_horizontal_m)
        assert sum(res.sources[v].moved for v in res.sources) > 0  # the barrier acted
        if layer == 0.0:
            assert res.min_3d_m >= base.min_separation_m


def test_an_idle_member_gets_work():
    # 5 members, 3 tasks (two narrow peaks and one wide hill): some members win no task, yet
    # every member flies on (to the best unclaimed residual per distance) and sweeps the hill.
    gm = GaussianMixture.from_std([0.4, 0.4, 0.2], [[-8.0, -8.0], [8.0, 8.0], [6.0, -6.0]],
                                  [[1.0, 1.0], [1.0, 1.0], [5.0, 5.0]], bounds=(-12.0, 12.0, -12.0, 12.0))
    res = simulate(gm, spread_starts((0.0, 0.0), 5, gm.bounds), t_end=40.0)
    assert len(res.nodes[1].tasks) == 3
    idle = [v for v, n in res.nodes.items() if not n.auction.bundle]
    assert len(idle) >= 2
    settle = FleetConfig().start_settle_s
    for v in idle:
        t, xy = res.paths[v]
        flown = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
        assert flown >= 0.9 * 0.7 * (40.0 - settle), (v, flown)  # it never stopped
        assert not res.sources[v].done
        raster = CoverageRaster(gm, 1.0)
        raster.stamp_path(xy)
        assert raster.covered_fraction() > 0.02, v  # its flight swept map mass, not empty ground
