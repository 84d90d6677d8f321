"""The fleet in the planner-level simulation over the in-memory bus: lossy links, who surveys
which peak, a killed member, a partition and its heal."""

import numpy as np
import pytest

from companion.fleet.bus import MemoryHub
from companion.maps import GaussianMixture
from companion.planner.waypoints import SPIRAL
from testkit.bench.fleet_sim import simulate, spread_starts

MAP = GaussianMixture.from_std(
    np.full(6, 1 / 6), [[-9.0, -9.0], [-9.0, 9.0], [9.0, -9.0], [9.0, 9.0], [0.0, 0.0], [0.0, -10.0]],
    np.full((6, 2), 1.5), bounds=(-14.0, 14.0, -14.0, 14.0))


def _held_everything(res, tail_s=3.0):
    """Each member holds every other live member's segments but the last few seconds'."""
    for vid, node in res.nodes.items():
        for other, onode in res.nodes.items():
            if other == vid or onode.bus.closed:
                continue
            own = len(onode.coverage.own)
            recent = int(np.ceil(tail_s * 0.7 / 0.5)) + 2  # segments of the last seconds at 0.7 m/s
            assert node.coverage.held(other) >= own - recent, (vid, other)


@pytest.mark.parametrize("loss, dup, reorder", [(0.0, 0.0, 0.0), (0.3, 0.2, 0.2)])
def test_lossy_links_share_coverage_exactly_once(loss, dup, reorder):
    hub = MemoryHub(loss=loss, duplicate=dup, reorder=reorder, seed=3)
    res = simulate(MAP, spread_starts((0.0, 0.0), 2, MAP.bounds), t_end=60.0, hub=hub)
    _held_everything(res)
    for vid, node in res.nodes.items():
        cov = node.coverage
        held = sum(h.prefix + len(h.beyond) for h in cov._held.values())
        assert cov.merged == held and cov.refused == 0 and cov.dropped_stale == 0
        assert res.sources[vid].merged == cov.merged  # each merged segment reached the planner once
    if loss:
        assert hub.lost > 0 and hub.duplicated > 0 and hub.reordered > 0
        assert max(n.coverage.duplicates for n in res.nodes.values()) > 0


def test_two_members_never_spiral_on_the_same_peak():
    spirals = []

    def probe(t, members):
        centres = []
        for vid, (node, src, alive) in members.items():
            if alive and src.gen.state == SPIRAL and src.gen.spiral is not None:
                d = np.hypot(*(node.tasks - src.gen.spiral.center).T)
                if d.min() <= node.cfg.claim_radius_m:
                    centres.append(int(np.argmin(d)))
        spirals.append(centres)

    res = simulate(MAP, spread_starts((0.0, 0.0), 3, MAP.bounds), t_end=120.0, on_step=probe)
    busy = [c for c in spirals if c]
    assert len(busy) > 100  # they did survey peaks
    assert all(len(c) == len(set(c)) for c in spirals)
    assert res.min_3d_m >= 2.0
    # all three took part, each on its own peaks
    assert all(len(res.nodes[v].coverage.own) > 50 for v in (1, 2, 3))


def test_a_killed_member_is_noticed_and_its_tasks_taken_over():
    bundles = {}

    def probe(t, members):
        if abs(t - 20.0) < 1e-6:
            bundles.update({v: [k for k, _ in n.auction.bundle] for v, (n, _, _) in members.items()})

    res = simulate(MAP, spread_starts((0.0, 0.0), 3, MAP.bounds), t_end=100.0, kill={3: 20.0}, on_step=probe)
    for vid in (1, 2):
        lost = [t for t, kind, v in res.nodes[vid].events if kind == "lost" and v == 3]
        assert lost and 20.0 < lost[0] <= 20.0 + res.nodes[vid].cfg.loss_timeout_s + 0.5
    assert bundles[3], "member 3 held tasks when it was killed"
    for task in bundles[3]:
        n1 = res.nodes[1]
        taken = any(task in [k for k, _ in res.nodes[v].auction.bundle] for v in (1, 2))
        assert taken or n1.auction.done[task] or res.nodes[2].auction.done[task], task


def test_partition_then_heal_merges_the_residuals():
    views = []

    def probe(t, members):
        if t > 53.0:
            (n1, _, _), (n2, _, _) = members[1], members[2]
            views.append((n1.auction.winners(n1.others_claims()), n2.auction.winners(n2.others_claims())))

    res = simulate(MAP, spread_starts((0.0, 0.0), 2, MAP.bounds), t_end=90.0,
                   partition=(10.0, 50.0, [["1"], ["2"]]), on_step=probe)
    for vid, other in ((1, 2), (2, 1)):
        kinds = [(kind, t) for t, kind, v in res.nodes[vid].events if v == other]
        assert [k for k, _ in kinds][:3] == ["joined", "lost", "joined"]
        assert 10.0 < kinds[1][1] < 10.0 + 4.0 and 50.0 <= kinds[2][1] < 52.0
    _held_everything(res)
    # after the heal the two agree on who wins every claimed task (views a step apart aside)
    claimed = [v for v in views if v[0] or v[1]]
    assert claimed and sum(a == b for a, b in claimed) >= 0.9 * len(claimed)
