"""The Fig. 3.7 state machine: transitions, bounds, map updates, coverage mode, spacing."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.config import PlannerConfig
from companion.maps import load_map
from companion.maps import GaussianMixture, random_mixture
from companion.planner import WaypointGenerator
from companion.planner.waypoints import GLOBAL, LOCAL, SPIRAL, SPIRAL_FIT, Waypoint

THESIS = PlannerConfig(mode="thesis")
COVERAGE = PlannerConfig(mode="coverage")


def run(gen, n=None, budget=None):
    wps, length = [], 0.0
    for _ in range(n or 100_000):
        w = gen.next_waypoint()
        if wps:
            length += float(np.hypot(*(w.xy - wps[-1].xy)))
        wps.append(w)
        if gen.done or (budget is not None and length >= budget):
            break
    return wps


def runs_of(wps):
    """Consecutive states compressed: [(state, first waypoint, last waypoint), ...]."""
    out = []
    for w in wps:
        if out and out[-1][0] == w.state:
            out[-1][2] = w
        else:
            out.append([w.state, w, w])
    return out


@pytest.fixture
def single():
    return GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.5, 1.5]], bounds=(-10, 10, -10, 10))


@pytest.fixture
def peaked():
    """A peak whose local region is wide: a far, flat Gaussian sets the oracle's small m."""
    return GaussianMixture.from_std([1.0, 1.0], [[0.0, 0.0], [8.0, 8.0]], [[1.5, 1.5], [4.0, 4.0]], bounds=(-10, 10, -10, 10))


@pytest.fixture
def six_near(configs_dir):
    return load_map(configs_dir / "maps" / "six_near.yaml")


# -- a scripted optimizer to fire transitions on demand ---------------------------------------
class ScriptedOptimizer:
    """Stands in for HybridOptimizer: yields (x, mode) from a script."""

    def __init__(self, script, local_at=lambda x: False):
        self.script = list(script)
        self.x = np.zeros(2)
        self.mode = "global"
        self.iteration = 0
        self.local_at = local_at

    def supervisor_wants_local(self, x):
        return bool(self.local_at(x))

    def reset(self, x0):
        self.x = np.array(x0, float)
        self.iteration = 0
        self.mode = "local" if self.local_at(self.x) else "global"

    def step(self):
        x, mode = self.script.pop(0)
        switched = mode if mode != self.mode else None
        self.x, self.mode = np.array(x, float), mode
        self.iteration += 1
        return self.x, switched


def scripted(umap, script, config=THESIS, start=(0.0, 0.0)):
    gen = WaypointGenerator(umap, replace(config, waypoint_spacing_m=0.0), start=start)
    gen._opt = ScriptedOptimizer(script)
    gen._opt.reset(start)
    assert gen.next_waypoint().state == GLOBAL  # the start
    return gen


def test_global_local_switches_follow_the_supervisor(single):
    script = [((-4.0, 0.0), "global"), ((-3.0, 0.0), "local"), ((-2.0, 0.0), "local"), ((-1.5, 0.0), "global")]
    gen = scripted(single, script, start=(-5.0, 0.0))
    states = [gen.next_waypoint().state for _ in range(4)]
    assert states == [GLOBAL, LOCAL, LOCAL, GLOBAL]


def test_stall_enters_fit_then_spiral(single):
    script = [((-1.0, 0.0), "local"), ((-0.2, 0.1), "local"), ((-0.19, 0.1), "local")]
    gen = scripted(single, script, start=(-2.0, 0.0))
    assert gen.next_waypoint().state == LOCAL
    assert gen.next_waypoint().state == LOCAL
    fit = gen.next_waypoint()  # moved 0.01 < stall_distance 0.05
    assert fit.state == SPIRAL_FIT and gen.state == SPIRAL_FIT
    # the fitted centre (the quadratic's maximum, inside the 0.5 m window) moves toward the peak
    assert np.linalg.norm(fit.xy) < np.linalg.norm([-0.19, 0.1])
    nxt = gen.next_waypoint()
    assert nxt.state == SPIRAL and gen.state == SPIRAL
    assert np.linalg.norm(nxt.xy - fit.xy) == pytest.approx(math.sqrt(2 / math.pi), rel=0.3)


def test_moves_below_stall_distance_are_not_emitted(single):
    script = [((-1.0, 0.0), "local"), ((-0.97, 0.0), "local")]  # 0.03 from the last waypoint...
    gen = scripted(single, script, config=replace(THESIS, stall_distance_m=0.02), start=(-2.0, 0.0))
    gen._opt.script.append(((-0.985, 0.0), "local"))  # ...and 0.015 from the previous iterate
    assert gen.next_waypoint().xy[0] == pytest.approx(-1.0)
    w = gen.next_waypoint()
    assert w.state == LOCAL and w.xy[0] == pytest.approx(-0.97)
    assert gen.next_waypoint().state == SPIRAL_FIT


def _exit_conditions(umap, centre, h_centre, p, cfg):
    g = umap.gradient(p)
    v = centre - p
    cos = float(g @ v) / (np.linalg.norm(g) * np.linalg.norm(v))
    angle = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
    return angle > cfg.exit_angle_deg, float(umap.value(p)) < cfg.exit_ratio * h_centre


def _check_spiral_exits(umap, wps, cfg):
    fired = []
    for k, w in enumerate(wps):
        if w.state != SPIRAL_FIT:
            continue
        centre, h_c = w.xy, float(umap.value(w.xy))
        j = k + 1
        while j < len(wps) and wps[j].state == SPIRAL:
            angle, ratio = _exit_conditions(umap, centre, h_c, wps[j].xy, cfg)
            last = j + 1 >= len(wps) or wps[j + 1].state != SPIRAL
            if not last:
                assert not (angle or ratio), (k, j)
            j += 1
        if j < len(wps) and j > k + 1:
            fired.append(_exit_conditions(umap, centre, h_c, wps[j - 1].xy, cfg))
            assert any(fired[-1])
            assert wps[j].state in (GLOBAL, LOCAL)
    return fired


def test_spiral_exits_on_value_ratio(single):
    wps = run(WaypointGenerator(single, THESIS, start=(-6.0, 4.0)), n=400)
    fired = _check_spiral_exits(single, wps, THESIS)
    assert fired and fired[0] == (False, True)  # a lone Gaussian: the gradient always points in


def test_spiral_exits_on_gradient_angle():
    gm = GaussianMixture.from_std([0.5, 1.0], [[0.0, 0.0], [3.5, 0.0]], [[1.0, 1.0], [1.0, 1.0]], bounds=(-8, 8, -8, 8))
    wps = run(WaypointGenerator(gm, THESIS, start=(-2.0, -1.0)), n=400)
    fired = _check_spiral_exits(gm, wps, THESIS)
    assert fired[0] == (True, False)  # the first spiral is left toward the other peak...
    c = WaypointGenerator(gm, THESIS, start=(-2.0, -1.0))
    run(c, n=400)
    assert np.linalg.norm(c.spiral_centres()[1] - [3.5, 0.0]) < 0.1  # ...and climbs it


def test_thesis_mode_reproduces_fig_3_7_on_six_near(six_near):
    gen = WaypointGenerator(six_near, THESIS, start=(9.0, -9.0))
    wps = run(gen, n=2000)
    seq = [r[0] for r in runs_of(wps)]
    assert seq[:4] == [GLOBAL, LOCAL, SPIRAL_FIT, SPIRAL]  # climb, fit, spiral
    assert seq[4] in (GLOBAL, LOCAL)  # exit
    assert seq.count(SPIRAL_FIT) >= 2
    centres = gen.spiral_centres()
    assert np.linalg.norm(centres[1] - centres[0]) > 3.0  # climbed to another peak
    # each centre sits on a local maximum of the map
    for c in centres:
        assert np.linalg.norm(six_near.gradient(c)) < 2e-3
        assert np.all(np.linalg.eigvalsh(six_near.hessian(c)) < 0)
    assert gen.done  # ended on a peak it had already surveyed
    again = gen.next_waypoint()
    assert again is wps[-1] or np.array_equal(again.xy, wps[-1].xy)


def test_thesis_mode_circles_back_and_stops_on_a_single_gaussian(single):
    gen = WaypointGenerator(single, THESIS, start=(-6.0, 4.0))
    wps = run(gen, n=1000)
    assert gen.done and len(gen.spiral_centres()) == 1


def test_coverage_mode_never_respirals_the_same_centre(single):
    gen = WaypointGenerator(single, COVERAGE, start=(-6.0, 4.0))
    run(gen, budget=300.0)
    c = gen.spiral_centres()
    assert len(c) >= 1
    d = np.linalg.norm(c[:, None] - c[None], axis=-1) + np.eye(len(c)) * 1e9
    assert d.min() > 1.0
    near_peak = np.linalg.norm(c, axis=1) < 1.0
    assert near_peak.sum() == 1


def test_coverage_mode_visits_more_peaks_than_thesis_mode(six_near):
    t = WaypointGenerator(six_near, THESIS, start=(9.0, -9.0))
    c = WaypointGenerator(six_near, COVERAGE, start=(9.0, -9.0))
    run(t, budget=150.0)
    run(c, budget=150.0)
    assert len(c.spiral_centres()) > len(t.spiral_centres())



def test_coverage_spiral_rings_are_the_sensor_swath_apart_and_follow_the_peak():
    """Coverage mode flies a stadium spiral (rings 2 r apart everywhere), its core along the
    fitted major axis with half-length s1 - s2; thesis mode keeps the CLV spiral of eq. 3.24."""
    from companion.planner.spiral import ClvSpiral, StadiumSpiral

    gm = GaussianMixture.from_std([1.0], [[1.0, -2.0]], [[3.0, 1.0]], bounds=(-12, 12, -12, 12))
    cfg = replace(COVERAGE, sensor_radius_m=0.8)
    gen = WaypointGenerator(gm, cfg, start=(6.0, 3.0))
    run(gen, budget=40.0)
    sp = gen.spirals()[0][0]
    assert isinstance(sp, StadiumSpiral)
    assert sp.radius_step == pytest.approx(2 * 0.8)
    assert np.linalg.norm(sp.center - [1.0, -2.0]) < 0.1
    assert abs(math.cos(sp.shape.alpha)) > math.cos(math.radians(5))  # major axis: north
    assert sp.half_length == pytest.approx(3.0 - 1.0, rel=0.15)
    t = WaypointGenerator(gm, THESIS, start=(6.0, 3.0))
    run(t, budget=40.0)
    assert isinstance(t.spirals()[0][0], ClvSpiral)
    clv = WaypointGenerator(gm, replace(cfg, coverage_spiral="clv"), start=(6.0, 3.0))
    run(clv, budget=40.0)
    assert isinstance(clv.spirals()[0][0], ClvSpiral)


def test_coverage_mode_jumps_instead_of_spiralling_against_covered_ground(six_near):
    """A stop whose first ring (radius 2 r) is more than ``coverage_spiral_max_covered``
    covered does not spiral; with the test off (1.0) such stops do spiral."""
    seen = []

    def record(gen):
        inner = gen.policy.covered_around

        def spy(machine, x):
            v = inner(machine, x)
            seen.append((v, len(gen.spiral_centres())))
            return v

        gen.policy.covered_around = spy

    gen = WaypointGenerator(six_near, COVERAGE, start=(9.0, -9.0))
    record(gen)
    run(gen, budget=250.0)
    limit = COVERAGE.coverage_spiral_max_covered
    assert any(v > limit for v, _ in seen)  # the test fired
    n_spirals = len(gen.spiral_centres())
    after = [n for _, n in seen[1:]] + [n_spirals]
    for (v, before), n in zip(seen, after):
        if v > limit:
            assert n == before  # no spiral started at that stop
    off = WaypointGenerator(six_near, replace(COVERAGE, coverage_spiral_max_covered=1.0), start=(9.0, -9.0))
    run(off, budget=250.0)
    assert len(off.spiral_centres()) > n_spirals

def test_waypoint_spacing_cap_and_minimum(six_near):
    cfg = replace(COVERAGE, waypoint_spacing_m=0.8)
    wps = run(WaypointGenerator(six_near, cfg, start=(-9.0, 9.0)), budget=120.0)
    for a, b in zip(wps, wps[1:]):
        d = float(np.hypot(*(b.xy - a.xy)))
        if b.state in (GLOBAL, LOCAL):
            assert d <= 0.8 + 1e-9
        if b.state != SPIRAL_FIT:
            assert d >= cfg.stall_distance_m - 1e-12
    assert [w.index for w in wps] == list(range(len(wps)))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    half=st.floats(3.0, 15.0),
    sx=st.floats(-1.0, 1.0),
    sy=st.floats(-1.0, 1.0),
    mode=st.sampled_from(["thesis", "coverage"]),
    method=st.sampled_from(["A+HB", "A+GD", "Adaptive", "A+TRN"]),
)
def test_no_waypoint_leaves_the_bounds(seed, half, sx, sy, mode, method):
    rng = np.random.default_rng(seed)
    b = (-half, half * 0.7, -half * 0.5, half)
    gm = random_mixture(int(rng.integers(1, 8)), rng, mean_range=(-12.0, 12.0), bounds=b)
    start = (b[0] + (sx + 1) / 2 * (b[1] - b[0]), b[2] + (sy + 1) / 2 * (b[3] - b[2]))
    gen = WaypointGenerator(gm, PlannerConfig(mode=mode, method=method), start=start)
    for w in run(gen, n=120):
        assert b[0] <= w.xy[0] <= b[1] and b[2] <= w.xy[1] <= b[3]
        assert np.all(np.isfinite(w.xy))


def test_new_map_resets_the_union_and_starts_from_the_last_waypoint(six_near, single):
    gen = WaypointGenerator(six_near, COVERAGE, start=(9.0, -9.0))
    wps = run(gen, n=80)
    assert len(gen.covered_waypoints()) == 80
    last = wps[-1].xy
    gen.update_map(single, reset_coverage=True)
    assert gen.num_maps == 2 and gen.map_index == 1
    first = gen.covered_waypoints()
    assert first.shape == (1, 2) and np.array_equal(first[0], last)  # eq. 1.4
    assert len(gen.covered_waypoints(0)) == 80  # the old union is kept for scoring
    x = np.array([2.0, -5.0])  # covered under the old map; reset_coverage forgets it
    assert gen.surface.value(x) == pytest.approx(single.value(x))
    w = gen.next_waypoint()
    assert w.map_index == 1 and np.hypot(*(w.xy - last)) <= gen.config.waypoint_spacing_m + 1e-9
    assert len(gen.covered_waypoints()) == 2


def test_new_map_in_local_state_keeps_local_only_if_still_local(peaked):
    far = GaussianMixture.from_std([1.0], [[8.0, 8.0]], [[1.0, 1.0]], bounds=(-10, 10, -10, 10))
    for new_map, expected in ((peaked, LOCAL), (far, GLOBAL)):
        gen = WaypointGenerator(peaked, THESIS, start=(-3.5, 0.0))
        for _ in range(100):
            if gen.state == LOCAL:
                break
            gen.next_waypoint()
        gen.next_waypoint()
        assert gen.state == LOCAL
        gen.update_map(new_map)
        assert gen.state == expected


def test_new_map_in_spiral_continues_only_in_a_non_plateau_region(peaked):
    far = GaussianMixture.from_std([1.0], [[8.0, 8.0]], [[1.0, 1.0]], bounds=(-10, 10, -10, 10))
    for new_map, expected in ((peaked, SPIRAL), (far, GLOBAL)):
        gen = WaypointGenerator(peaked, THESIS, start=(-3.5, 0.0))
        for _ in range(200):
            if gen.state == SPIRAL:
                break
            gen.next_waypoint()
        gen.next_waypoint()
        before = gen.spiral.center.copy()
        gen.update_map(new_map)
        assert gen.state == expected
        w = gen.next_waypoint()
        if expected == SPIRAL:
            assert w.state == SPIRAL and np.array_equal(gen.spiral.center, before)
        else:
            assert w.state in (GLOBAL, LOCAL)


def test_observed_trajectory_is_removed_from_the_residual(single):
    gen = WaypointGenerator(single, COVERAGE, start=(-6.0, 4.0))
    for y in np.linspace(-3, 3, 61):
        gen.observe((0.0, y))
    assert gen.surface.value([0.0, 0.0]) == pytest.approx(single.value([0.0, 0.0]))  # not yet
    gen.surface.field.commit()  # the generator commits when the optimizer restarts
    assert gen.surface.value([0.0, 0.0]) < 0.05 * single.value([0.0, 0.0])


def test_runs_on_a_grid_map(single):
    grid = single.discretize(0.2)
    for cfg in (THESIS, COVERAGE):
        gen = WaypointGenerator(grid, cfg, start=(-6.0, 4.0))
        wps = run(gen, n=150)
        assert SPIRAL in {w.state for w in wps}
        assert isinstance(wps[0], Waypoint)


def test_update_before_the_first_waypoint_still_starts_at_the_start(single, six_near):
    gen = WaypointGenerator(single, COVERAGE, start=(-6.0, 4.0))
    gen.update_map(six_near)
    w = gen.next_waypoint()
    assert np.array_equal(w.xy, [-6.0, 4.0]) and w.map_index == 1 and w.index == 0
    assert gen.covered_waypoints().shape == (1, 2)


def test_waypoints_are_read_only_copies(single):
    gen = WaypointGenerator(single, THESIS, start=(-6.0, 4.0))
    w = gen.next_waypoint()
    with pytest.raises(ValueError):
        w.xy[0] = 3.0
    gen.next_waypoint()
    assert np.array_equal(gen.covered_waypoints()[0], [-6.0, 4.0])
