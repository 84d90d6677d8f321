"""The fleet in the planner-level simulation over the in-memory bus: lossy links, who surveys
which peak, a killed member, a partition and its heal."""

import numpy as np
import pytest

from companion.fleet.bus import MemoryHub
from companion.fleet.settings import FleetConfig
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

    cfg = FleetConfig(vehicle_id=1, lane_sweep=False)  # the spirals (before the sixth pass)
    res = simulate(MAP, spread_starts((0.0, 0.0), 3, MAP.bounds), t_end=120.0, on_step=probe, fleet_config=cfg)
    busy = [c for c in spirals if c]
    assert len(busy) > 100  # they did survey peaks
    assert all(len(c) == len(set(c)) for c in spirals)
    assert res.min_3d_m >= 2.0
    # all three took part, each on its own peaks
    assert all(len(res.nodes[v].coverage.own) > 50 for v in (1, 2, 3))


def test_two_members_never_fly_lanes_over_the_same_task_at_once():
    sweeps = []

    def probe(t, members):
        sweeps.append([(vid, src.policy.sweeping()) for vid, (node, src, alive) in members.items()
                       if alive and src.policy.sweeping() is not None])

    res = simulate(MAP, spread_starts((0.0, 0.0), 3, MAP.bounds), t_end=120.0, on_step=probe)
    tasks = [[k for _, k in s] for s in sweeps]
    assert sum(1 for c in tasks if len(c) >= 2) > 100  # they swept at the same time, often
    assert all(len(c) == len(set(c)) for c in tasks)
    assert res.min_horizontal_m >= 2.0 and res.min_3d_m >= 2.0
    # all three took part, each on its own tasks
    assert all(len({k for s in sweeps for v, k in s if v == vid}) >= 2 for vid in (1, 2, 3))
    assert all(len(res.nodes[v].coverage.own) > 50 for v in (1, 2, 3))


def test_lanes_run_over_the_target_disc_a_swath_apart_from_the_near_side():
    res = simulate(MAP, [(0.0, 0.0)], t_end=1.0)  # one member: no task is another's
    src, node = res.sources[1], res.nodes[1]
    machine = src.gen
    task = int(np.argmax(np.hypot(*node.tasks.T)))  # a peak far from where it flew
    centre = node.tasks[task]
    here = centre + np.array([-6.0, 0.0])  # south of the disc
    pts = np.array(src.policy.lanes(machine, task, here))
    rows = np.unique(np.round(pts[:, 0], 6))
    assert len(rows) == 2  # the lanes 0.9 m from the centre (2.7 m out: 0.2 of the peak, below the floor)
    assert np.allclose(np.diff(rows), 1.8)  # lanes along east a swath (2 r) x 0.9 apart
    assert abs(pts[0, 0] - rows[0]) < 1e-6  # from the south side, the side nearest to it
    assert np.all(np.hypot(*(pts - centre).T) <= node.cfg.claim_radius_m + 1e-9)
    # a serpentine: consecutive lanes flown in opposite directions
    dirs = [np.sign(pts[np.isclose(pts[:, 0], r)][-1, 1] - pts[np.isclose(pts[:, 0], r)][0, 1]) for r in rows]
    assert all(a * b < 0 for a, b in zip(dirs[:-1], dirs[1:]))
    # each lane over the points above the floor: half the best on the lanes, i.e. at least half
    # the peak's value on the lane 0.9 m from its centre (sigma 1.5 m)
    h = float(np.asarray(MAP.value(centre.reshape(1, 2)))[0])
    v = np.asarray(machine.surface.value(pts))
    assert np.all(v >= node.cfg.lane_floor * h * np.exp(-0.81 / (2 * 1.5 ** 2)) * 0.98)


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


def test_the_lane_settings_are_read_and_checked_at_the_edge(tmp_path):
    from mavwire.typed_config import ConfigError
    from companion.fleet.member import load_fleet_file

    f = tmp_path / "fleet.yaml"
    f.write_text("vehicle_id: 2\nlane_sweep: false\nlane_floor: 0.3\n")
    cfg = load_fleet_file(f, FleetConfig())
    assert cfg.lane_sweep is False and cfg.lane_floor == 0.3
    assert FleetConfig().lane_sweep is True and FleetConfig().lane_floor == 0.5
    for bad, key in (("lane_floor: 2.0", "fleet.lane_floor"), ("lane_sweep: maybe", "fleet.lane_sweep")):
        f.write_text(f"vehicle_id: 2\n{bad}\n")
        with pytest.raises(ConfigError, match=key):
            load_fleet_file(f, FleetConfig())
