"""Separation with waypoints given out ahead of the flight (issue 18, fifth pass): a flight's
follower holds about three legs and the survey's worker computes more ahead, so a waypoint is
flown seconds after it was planned. The committed path on the wire is every waypoint given out
and not flown (not the newest four: the turns in between went unseen and two members met at
0.9 m in a 3-member stub flight), and members that start together plan their first burst of
waypoints one after another (by id), each having heard the ones before it."""

import dataclasses

import numpy as np

from companion.config import PlannerConfig
from companion.fleet.bus import MemoryHub
from companion.fleet.node import FleetNode
from companion.fleet.settings import FleetConfig
from companion.fleet.source import FleetWaypoints
from companion.maps import GaussianMixture
from testkit.bench.fleet import bench_maps
from testkit.bench.fleet_sim import simulate, spread_starts

GM = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=(-30, 30, -30, 30))


def _source(node):
    pcfg = dataclasses.replace(PlannerConfig(), mode="coverage", sensor_radius_m=1.0)
    return FleetWaypoints(node, GM, pcfg, (-10.0, -10.0), claim_radius_m=4.0, min_separation_m=2.0)


def test_every_waypoint_given_out_and_not_flown_is_on_the_wire():
    hub = MemoryHub()
    a = FleetNode(FleetConfig(vehicle_id=1, start_settle_s=0.0), hub.connect("1"), GM)
    b = FleetNode(FleetConfig(vehicle_id=2), hub.connect("2"), GM)
    src = _source(a)
    src.observe((-10.0, -10.0))
    a.step(0.0)
    wps = [np.asarray(src.next_waypoint().xy) for _ in range(9)]  # a follower's legs and a worker's buffer
    src.observe(0.5 * (wps[1] + wps[2]))  # flying the third leg
    assert not src.done
    np.testing.assert_allclose(a.plan, wps[2:])  # 7 ahead (the newest four before)
    a.step(1.0)
    b.step(1.0)
    np.testing.assert_allclose(b.peers[1].plan, wps[2:], atol=1e-5)
    segs = b.others_segments()  # the position, then every waypoint ahead in order
    np.testing.assert_allclose(segs[1:7, 0], wps[2:8], atol=1e-5)
    src.observe(wps[5])  # further on: what is behind is dropped for good
    assert not src.done
    np.testing.assert_allclose(a.plan, wps[5:])


def _first_moves(nodes, srcs, surveying) -> dict:
    """Step the members every 0.05 s for 4 s, each observed at one start while
    ``surveying(k, t)``: {member: the time its first waypoint leaves the start}."""
    start = np.array([-10.0, -10.0])
    first = {}
    for i in range(80):
        t = 0.05 * i
        for k in nodes:
            nodes[k].step(t)
            if surveying(k, t):
                srcs[k].observe(start)
            wp = np.asarray(srcs[k].next_waypoint().xy)
            if k not in first and not np.allclose(wp, start):
                first[k] = t
    return first


def test_members_that_start_together_move_one_after_another_by_id():
    hub = MemoryHub()
    cfg = FleetConfig(publish_rate_hz=2.0, start_settle_s=1.0)
    nodes = {k: FleetNode(dataclasses.replace(cfg, vehicle_id=k), hub.connect(str(k)), GM) for k in (1, 2, 3)}
    srcs = {k: _source(n) for k, n in nodes.items()}
    first = _first_moves(nodes, srcs, lambda k, t: t >= 1.0 - 1e-9)  # the surveys begin at t = 1, after the settling
    assert abs(first[1] - 1.0) < 0.051  # the lowest id at once
    assert first[2] - first[1] >= 0.75 - 1e-9  # 1.5 publish periods per member of a lower id
    assert first[3] - first[2] >= 0.75 - 1e-9
    assert first[3] - first[1] < 1.6


def test_a_member_that_began_first_waits_for_one_of_a_lower_id_to_move():
    hub = MemoryHub()
    cfg = FleetConfig(publish_rate_hz=2.0, start_settle_s=0.0, loss_timeout_s=5.0)
    nodes = {k: FleetNode(dataclasses.replace(cfg, vehicle_id=k), hub.connect(str(k)), GM) for k in (1, 2)}
    srcs = {k: _source(n) for k, n in nodes.items()}
    first = _first_moves(nodes, srcs, lambda k, t: t >= (2.0 if k == 1 else 0.0))  # member 2 surveys from 0 s, member 1 from 2 s
    assert abs(first[1] - 2.0) < 0.051
    assert first[2] > first[1]  # it waited for member 1's committed path
    assert first[2] - first[1] < 1.0  # one message later, not the timeout


def test_a_member_of_a_lower_id_joining_later_does_not_stop_one_that_moves():
    hub = MemoryHub()
    cfg = FleetConfig(publish_rate_hz=2.0, start_settle_s=0.0)
    late = FleetNode(dataclasses.replace(cfg, vehicle_id=5), hub.connect("5"), GM)
    src = _source(late)
    late.step(0.0)
    src.observe((-10.0, -10.0))
    wps = [np.asarray(src.next_waypoint().xy) for _ in range(2)]  # the start, then on
    assert not np.allclose(wps[1], (-10.0, -10.0))
    early = FleetNode(dataclasses.replace(cfg, vehicle_id=4), hub.connect("4"), GM)
    early.step(0.5)
    late.step(0.6)
    assert 4 in late.peers
    nxt = np.asarray(src.next_waypoint().xy)
    assert not np.allclose(nxt, wps[1])  # it moves on (no hold for the newcomer's turn)


def test_members_with_waypoints_given_out_ahead_keep_the_horizontal_minimum():
    # seed 2024 map 2, three members 3 m apart, each flying 7 waypoints behind its plan (as the
    # stubs' flights do): the newest-four committed path and the common first burst let two
    # members pass 0.97 m apart here
    umap, s0 = bench_maps(2024, 3)[2]
    r = simulate(umap, spread_starts(s0, 3, umap.bounds), v=0.7, t_end=40.0, radius=1.0, ahead=7)
    assert r.min_horizontal_m >= 2.0
    assert r.scores[-1] > 0.2  # they did survey


def test_members_flying_one_waypoint_at_a_time_move_by_id_without_the_loss_timeout():
    # nothing given out ahead (the planner-level bench): a member's committed path is its one
    # next waypoint, never two; the next id sees it move when that waypoint changes, so it goes
    # one turn (1.5 publish periods) after it, not after loss_timeout_s (3 s: the old rule)
    cfg = FleetConfig(vehicle_id=1, publish_rate_hz=2.0, start_settle_s=1.0, loss_timeout_s=3.0)
    starts = spread_starts((-10.0, -10.0), 3, GM.bounds)
    r = simulate(GM, starts, v=0.7, t_end=8.0, radius=1.0, fleet_config=cfg)
    moved = {}
    for vid, (t, xy) in r.paths.items():
        away = np.hypot(*(xy - xy[0]).T) > 0.3
        moved[vid] = float(t[np.argmax(away)]) if away.any() else np.inf
    assert moved[1] < moved[2] < moved[3]  # by id
    assert moved[1] < 2.0  # after the settling (1 s)
    assert moved[3] < 1.0 + 3.0  # member 3 did not wait the loss timeout after the settling
