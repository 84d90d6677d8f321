"""The bundle auction: consensus from the others' bundles, release, loss, and the separation helpers."""

import numpy as np

from companion.fleet.allocation import BundleAuction, disc_samples, task_worth
from companion.fleet.separation import altitude_for, deconflict

POINTS = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
WORTH = np.array([1.0, 1.0, 1.0, 1.0])
LEFT = np.ones(4)


def _round(members, here, others_of):
    for vid, a in members.items():
        a.update(here[vid], WORTH, LEFT, others_of(vid))


def test_two_members_converge_on_disjoint_bundles_without_a_centre():
    a = {1: BundleAuction(1, POINTS, bundle_size=2), 2: BundleAuction(2, POINTS, bundle_size=2)}
    here = {1: np.array([0.0, 1.0]), 2: np.array([1.0, 0.0])}  # both nearest to task 0
    for _ in range(4):
        _round(a, here, lambda v: {u: a[u].claims() for u in a if u != v})
    t1 = {k for k, _ in a[1].bundle}
    t2 = {k for k, _ in a[2].bundle}
    assert t1 and t2 and not (t1 & t2)
    assert a[1].winners({2: a[2].claims()}) == a[2].winners({1: a[1].claims()})


def test_a_higher_bid_takes_the_task_and_the_loser_releases_the_rest_of_its_bundle():
    a = BundleAuction(1, POINTS, bundle_size=3)
    a.update([0.0, 0.0], WORTH, LEFT, {})
    first = a.bundle[0][0]
    a.update([0.0, 0.0], WORTH, LEFT, {2: ((first, 10.0),)})
    assert first not in [k for k, _ in a.bundle]
    assert a.winners({2: ((first, 10.0),)})[first] == 2


def test_ties_go_to_the_lower_id_and_a_lost_member_frees_its_tasks():
    a = BundleAuction(2, POINTS, bundle_size=4)
    a.update([0.0, 0.0], WORTH, LEFT, {1: tuple((k, 100.0) for k in range(4))})
    assert a.bundle == []
    a.update([0.0, 0.0], WORTH, LEFT, {})  # member 1 lost: absent from the others
    assert sorted(k for k, _ in a.bundle) == [0, 1, 2, 3]


def test_done_tasks_are_released_and_not_taken():
    a = BundleAuction(1, POINTS, bundle_size=4)
    left = np.array([1.0, 0.1, 1.0, 1.0])
    a.update([0.0, 0.0], WORTH, left, {})
    assert 1 not in [k for k, _ in a.bundle] and a.done[1]


def test_worth_of_a_covered_disc_is_zero():
    pts = disc_samples(POINTS[:2], 2.0)
    assert pts.shape == (2, 25, 2)
    h = np.ones((2, 25))
    c = np.zeros((2, 25))
    c[1] = 1.0
    worth, frac = task_worth(h, c)
    np.testing.assert_allclose(worth, [1.0, 0.0])
    np.testing.assert_allclose(frac, [1.0, 0.0])


def test_deconflict_and_layers():
    out = deconflict([0.5, 0.0], [[0.0, 0.0]], 2.0)
    assert np.hypot(*out) >= 2.0 and out[0] > 0
    np.testing.assert_array_equal(deconflict([5.0, 0.0], [[0.0, 0.0]], 2.0), [5.0, 0.0])
    assert [altitude_for(v, 1.0, 2.0) for v in (1, 2, 3)] == [1.0, 3.0, 5.0]


def test_every_member_is_deconflicted_against_whatever_its_layer():
    from companion.fleet.bus import MemoryHub
    from companion.fleet.node import FleetNode
    from companion.fleet.settings import FleetConfig
    from companion.maps import GaussianMixture

    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 2.0]], bounds=(-10, 10, -10, 10))
    hub = MemoryHub()
    nodes = [FleetNode(FleetConfig(vehicle_id=k + 1), hub.connect(str(k)), gm, altitude_m=alt)
             for k, alt in enumerate((1.0, 1.5, 3.0))]
    for k, n in enumerate(nodes):
        n.observe((float(k), 0.0))
    for t in (0.0, 0.6):
        for n in nodes:
            n.step(t)
    pts = nodes[0].others_points()
    # member 2 (0.5 m above) and member 3 (2 m above, another layer): each its position, its
    # position predicted now and a publish period on (standing still: the same) and its plan (none)
    assert sorted(map(tuple, pts.tolist())) == [(1.0, 0.0)] * 3 + [(2.0, 0.0)] * 3
    near = nodes[0].nearest((0.0, 0.0, -1.0))
    assert near[2] == 2 and near[0] == 1.0 and abs(near[1] - 0.5) < 1e-6


def test_a_member_joining_late_gets_the_coverage_so_far():
    from companion.fleet.bus import MemoryHub
    from companion.fleet.node import FleetNode
    from companion.fleet.settings import FleetConfig
    from companion.maps import GaussianMixture

    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[4.0, 4.0]], bounds=(-20, 20, -20, 20))
    hub = MemoryHub(loss=0.2, seed=5)
    a = FleetNode(FleetConfig(vehicle_id=1), hub.connect("1"), gm)
    t = 0.0
    for k in range(400):  # 40 s alone: a long path, 0.07 m per step
        t = 0.1 * k
        a.observe((-18.0 + 0.07 * k * np.cos(0.01 * k), 0.07 * k * np.sin(0.01 * k)))
        a.step(t)
    assert len(a.coverage.own) > 40
    b = FleetNode(FleetConfig(vehicle_id=2), hub.connect("2"), gm)
    b.observe((5.0, 5.0))
    for k in range(1, 200):  # 20 s together
        a.step(t + 0.1 * k)
        b.step(t + 0.1 * k)
    assert b.coverage.held(1) == len(a.coverage.own)
    assert len(b.take_segments()) == len(a.coverage.own)  # each once
