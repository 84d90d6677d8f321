"""Per-member homes (positions, segments and plans on the wire in the fleet's shared frame) and
committed paths (a new leg keeps the clearance from another member's whole committed path, not
only its points) — issue 18, third pass."""

import numpy as np

from companion.fleet.bus import MemoryHub
from companion.fleet.member import load_fleet_file
from companion.fleet.messages import decode
from companion.fleet.node import FleetNode
from companion.fleet.separation import deconflict_step, segment_segment_distances
from companion.fleet.settings import FleetConfig
from companion.maps import GaussianMixture

GM = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=(-30, 30, -30, 30))


def _pair(home_a, home_b):
    hub = MemoryHub()
    a = FleetNode(FleetConfig(vehicle_id=1, home_ned=home_a), hub.connect("1"), GM, altitude_m=1.0)
    b = FleetNode(FleetConfig(vehicle_id=2, home_ned=home_b), hub.connect("2"), GM, altitude_m=3.0)
    return hub, a, b


def test_members_with_different_homes_see_each_other_in_their_own_frames():
    # member 2's home is 10 m north, 4 m west and 1 m lower (down +1) of member 1's
    hub, a, b = _pair((0.0, 0.0, 0.0), (10.0, -4.0, 1.0))
    a.observe((2.0, 3.0))
    b.observe((-8.0, 7.0))  # in member 2's frame: (2, 3) in the shared frame, member 1's spot
    for k in range(12):
        b.observe((-8.0 + 0.25 * k, 7.0))
        b.set_plan([(-6.0, 7.0), (-5.0, 8.0)])
        a.step(0.1 * k)
        b.step(0.1 * k)
    b.step(2.0)  # its newest message, then heard
    a.step(2.0)
    pa = a.peers[2]
    # member 2's last position (-5.25, 7) in its frame is (4.75, 3) in member 1's (= shared)
    np.testing.assert_allclose(pa.position_ned[:2], (4.75, 3.0), atol=1e-5)
    # its altitude: 3 m up in its frame, whose origin is 1 m lower: 2 m up in member 1's frame
    np.testing.assert_allclose(pa.position_ned[2], -2.0, atol=1e-5)
    np.testing.assert_allclose(pa.plan, [(4.0, 3.0), (5.0, 4.0)], atol=1e-5)
    # its segments arrive where it flew, in member 1's frame
    segs = np.array(a.take_segments())
    assert len(segs) >= 5
    np.testing.assert_allclose(segs[:, :, 1], 3.0, atol=1e-5)
    assert 2.0 - 1e-5 <= segs[:, :, 0].min() and segs[:, :, 0].max() <= 4.75 + 1e-5
    # and back: member 1 at (2, 3) in its frame is at (-8, 7) in member 2's
    np.testing.assert_allclose(b.peers[1].position_ned[:2], (-8.0, 7.0), atol=1e-5)
    # the separation both measure is the same
    na = a.nearest((2.0, 3.0, -1.0))
    nb = b.nearest((-5.25, 7.0, -3.0))
    assert abs(na[0] - 2.75) < 1e-5 and abs(nb[0] - 2.75) < 1e-5 and abs(na[1] - 1.0) < 1e-5 and abs(nb[1] - 1.0) < 1e-5


def test_the_wire_carries_the_shared_frame():
    hub = MemoryHub()
    a = FleetNode(FleetConfig(vehicle_id=1, home_ned=(100.0, 50.0, -2.0)), hub.connect("1"), GM, altitude_m=1.0)
    listener = hub.connect("x")
    a.observe((1.0, 1.0))
    a.observe((2.0, 1.0))
    a.set_plan([(3.0, 1.0)])
    a.step(0.0)
    m = decode(listener.receive()[-1])
    np.testing.assert_allclose(m.position_ned, (102.0, 51.0, -3.0), atol=1e-4)
    np.testing.assert_allclose(m.plan, [(103.0, 51.0)], atol=1e-4)
    np.testing.assert_allclose(m.segments[-1], [(101.0, 51.0), (102.0, 51.0)], atol=1e-4)


def test_a_fleet_file_takes_the_home(tmp_path):
    f = tmp_path / "fleet.yaml"
    f.write_text("vehicle_id: 3\nhome_ned: [12.5, -3.0, 0.5]\n")
    assert load_fleet_file(f).home_ned == (12.5, -3.0, 0.5)
    f.write_text("vehicle_id: 3\nhome_ned: [12.5, -3.0]\n")
    try:
        load_fleet_file(f)
    except Exception as exc:  # a ConfigError naming the file and the key
        assert "home_ned" in str(exc) and str(f) in str(exc)
    else:
        raise AssertionError("a home of two numbers was accepted")


def test_segment_segment_distances():
    segs = np.array([[[0.0, -1.0], [0.0, 1.0]], [[3.0, 0.0], [3.0, 5.0]], [[-1.0, 2.0], [1.0, 2.0]]])
    d = segment_segment_distances((-1.0, 0.0), (1.0, 0.0), segs)
    np.testing.assert_allclose(d, [0.0, 2.0, 2.0])  # crossing, end to segment, parallel


def test_a_leg_across_another_members_committed_path_is_turned():
    # the other member stands at (0, -6) and has committed to fly north-east to (0, 6): its
    # points are far from our leg (6 m), but the leg crosses its path in the middle
    other = np.array([[0.0, -6.0], [0.0, 6.0]])
    path = np.array([[[0.0, -6.0], [0.0, 6.0]]])
    prev, goal = np.array([-0.5, 0.0]), np.array([0.25, 0.0])
    # against the points alone, the leg is clear and kept
    np.testing.assert_array_equal(deconflict_step(prev, goal, other, 2.5), goal)
    # against the committed path it is not: the new leg ends no closer to the path
    got = deconflict_step(prev, goal, other, 2.5, paths=path)
    assert not np.allclose(got, goal)
    assert segment_segment_distances(prev, got, path)[0] >= 0.5 - 1e-6


def test_the_committed_path_on_the_wire_is_what_lies_ahead():
    from companion.config import PlannerConfig
    from companion.fleet.source import FleetWaypoints
    import dataclasses

    hub = MemoryHub()
    a = FleetNode(FleetConfig(vehicle_id=1, start_settle_s=0.0), hub.connect("1"), GM)
    b = FleetNode(FleetConfig(vehicle_id=2), hub.connect("2"), GM)
    pcfg = dataclasses.replace(PlannerConfig(), mode="coverage", sensor_radius_m=1.0)
    src = FleetWaypoints(a, GM, pcfg, (-10.0, -10.0), claim_radius_m=4.0, min_separation_m=2.0)
    src.observe((-10.0, -10.0))
    a.step(0.0)
    wps = [np.asarray(src.next_waypoint().xy) for _ in range(4)]
    src.observe(wps[1])  # flown to the second: the first is behind
    assert not src.done
    np.testing.assert_allclose(a.plan, wps[1:])
    a.step(1.0)
    b.step(1.0)
    np.testing.assert_allclose(b.peers[1].plan, wps[1:], atol=1e-5)
    segs = b.others_segments()  # from its position through what lies ahead, then its track
    np.testing.assert_allclose(segs[0, 0], wps[1], atol=1e-5)
    np.testing.assert_allclose(segs[:3, 1], wps[1:], atol=1e-5)
    assert len(segs) == 4


def test_a_moving_members_predicted_track_is_part_of_its_committed_path():
    hub = MemoryHub()
    a = FleetNode(FleetConfig(vehicle_id=1), hub.connect("1"), GM)
    b = FleetNode(FleetConfig(vehicle_id=2), hub.connect("2"), GM)
    a.observe((0.0, 0.0))
    for k in range(11):  # b flies north at 1 m/s, publishing at 2 Hz
        b.observe((-10.0 + 0.1 * k, 3.0))
        b.step(0.1 * k)
        a.step(0.1 * k)
    track = a.others_segments()[-1]
    np.testing.assert_allclose(track[0], (-9.0, 3.0), atol=1e-5)
    np.testing.assert_allclose(track[1], (-9.0 + 1.0 * (0.0 + 1.0), 3.0), atol=1e-4)  # two periods ahead
    # a leg that ends 2.46 m from the track's end (2.7 m and more from b's announced points) is
    # clear against the points alone, and turned against the track; one clear of both is kept
    path = a.others_segments()
    np.testing.assert_array_equal(deconflict_step((-7.0, 0.0), (-7.0, 0.75), a.others_points(), 2.5), (-7.0, 0.75))
    got = deconflict_step((-7.0, 0.0), (-7.0, 0.75), a.others_points(), 2.5, paths=path)
    assert not np.allclose(got, (-7.0, 0.75))
    np.testing.assert_array_equal(deconflict_step((5.0, 0.0), (5.0, 0.75), a.others_points(), 2.5, paths=path),
                                  (5.0, 0.75))


def test_a_fleet_of_two_homes_flies_in_one_shared_frame():
    from companion.evaluation.metrics import CoverageRaster
    from testkit.bench.fleet_sim import local_map, simulate

    gm = GaussianMixture.from_std([0.5, 0.5], [[-6.0, -6.0], [6.0, 6.0]], [[2.0, 2.0], [2.0, 2.0]],
                                  bounds=(-12.0, 12.0, -12.0, 12.0))
    starts = np.array([[-10.0, -10.0], [10.0, 10.0]])
    np.testing.assert_allclose(local_map(gm, starts[1]).value([[0.0, 0.0]]), gm.value([[10.0, 10.0]]))
    got = {}

    def probe(t, members):
        got[t] = {vid: (node, src) for vid, (node, src, alive) in members.items()}

    r = simulate(gm, starts, homes=starts, t_end=30.0, on_step=probe)
    (n1, s1), (n2, s2) = got[max(got)][1], got[max(got)][2]
    # the same tasks in the shared frame: the auction talks about the same places
    np.testing.assert_allclose(n1.tasks + starts[0], n2.tasks + starts[1], atol=1e-6)
    # each took the peak nearest to its own launch point
    assert np.hypot(*(r.paths[1][1][-1] - [-6.0, -6.0])) < 6.0 and np.hypot(*(r.paths[2][1][-1] - [6.0, 6.0])) < 6.0
    # what member 2 flew, member 1 holds as covered where member 2 was (in member 1's frame)
    assert s1.merged > 20
    flown2 = r.paths[2][1][len(r.paths[2][1]) // 2]
    assert float(s1.gen.field.evaluate((flown2 - starts[0]).reshape(1, 2))[0]) > 0.5
    assert float(s1.gen.field.evaluate((np.array([6.0, -6.0]) - starts[0]).reshape(1, 2))[0]) < 0.1
    # and the fleet's union beats each member alone
    whole = CoverageRaster(gm, 1.0)
    for vid in (1, 2):
        whole.stamp_path(r.paths[vid][1])
    alone = CoverageRaster(gm, 1.0)
    alone.stamp_path(r.paths[1][1])
    assert whole.covered_fraction() > alone.covered_fraction() + 0.05


def test_a_shared_frame_map_moves_into_the_members_frame():
    from companion.fleet.frames import to_member_frame
    from companion.maps.grid import GridMap

    home = (10.0, -4.0, 1.0)
    moved = to_member_frame(GM, home)
    pts = np.array([[0.0, 0.0], [3.0, -2.0]])
    np.testing.assert_allclose(moved.value(pts - [10.0, -4.0]), GM.value(pts))
    assert moved.bounds == (-40.0, 20.0, -26.0, 34.0)
    grid = GridMap(np.arange(36.0).reshape(6, 6) + 1.0, origin=(0.0, 0.0), resolution=2.0)
    g2 = to_member_frame(grid, home)
    np.testing.assert_allclose(g2.value(pts + [1.0, 3.0] - [10.0, -4.0]), grid.value(pts + [1.0, 3.0]))
    assert to_member_frame(GM, (0.0, 0.0, 5.0)) is GM  # only north and east move a map

    class Other:
        bounds = (0.0, 1.0, 0.0, 1.0)

    try:
        to_member_frame(Other(), home)
    except ValueError as exc:
        assert "fleet.home_ned" in str(exc)
    else:
        raise AssertionError("an unknown map kind was moved")


def test_a_member_boxed_in_but_clear_holds_where_it_is():
    a = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    ring = 2.6 * np.stack([np.cos(a), np.sin(a)], -1)  # every heading leads within 2.5 m of one
    np.testing.assert_array_equal(deconflict_step((0.0, 0.0), (0.75, 0.0), ring, 2.5), (0.0, 0.0))
    # already too close to one: it backs out (a move, not a hold)
    got = deconflict_step((0.0, 0.0), (0.75, 0.0), [[1.0, 0.0]], 2.5)
    assert got[0] < 0.0
