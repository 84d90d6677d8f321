"""Issue 12: the replan's greedy sequence and ergodic spread (``replan_strategies``) and their
place in ``replan_choice.choose``. Residuals here are Gaussian mixtures built in the test."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner.lead_in import turn_angle
from companion.planner.replan_choice import choose
from companion.planner.replan_strategies import ergodic_sequence, greedy_sequence, local_grid
from companion.planner.residual import CoverageField, ResidualMap

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
MAX_TURN = math.radians(45.0)


def mixture(means, s=1.0, weights=None):
    w = weights or [1.0] * len(means)
    return GaussianMixture.from_std(w, means, [[s, s]] * len(means), bounds=BOUNDS)


def turns(x, heading, path):
    """The turn at each waypoint, the first against ``heading``."""
    pts = np.vstack([np.asarray(x, float)[None, :], path])
    seg = np.diff(pts, axis=0)
    prev = np.vstack([np.asarray(heading, float)[None, :], seg[:-1]])
    return [turn_angle(a, b) for a, b in zip(prev, seg)]


def test_local_grid_stays_in_bounds_and_spans_the_square():
    g = local_grid([9.5, 0.0], BOUNDS, 2.0, 0.5)
    assert g[:, 0].max() <= BOUNDS[1] and g[:, 0].min() == pytest.approx(7.5)
    assert g[:, 1].min() == pytest.approx(-2.0) and g[:, 1].max() == pytest.approx(2.0)
    assert len(g) == 6 * 9  # 7.5 .. 9.5 north (10.0 would be 10.0: 9.5 + 0.5 is in bounds)


def test_greedy_sequence_turns_toward_the_rich_side_within_the_limit():
    umap = mixture([[0.0, 3.0]])  # the mass is to the east; the vehicle heads north
    x, heading = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    pts = local_grid(x, BOUNDS, 8.0, 0.5)
    path = greedy_sequence(x, heading, pts, umap.value(pts), BOUNDS, radius=1.0, reach=2.0,
                           max_turn=MAX_TURN, step=1.0, depth=6)
    assert path.shape == (6, 2)
    assert max(turns(x, heading, path)) <= MAX_TURN + 1e-9
    assert np.allclose(np.hypot(*np.diff(np.vstack([x, path]), axis=0).T), 1.0)
    assert path[1, 1] > 0.5  # it has turned east
    # it passes near the peak and then does not stay on its own footprint
    assert np.hypot(*(path - [0.0, 3.0]).T).min() < 1.5


def test_greedy_sequence_never_heads_for_what_it_covered():
    """A thin ring of residual: the sequence walks along it instead of back over its footprint."""
    ang = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    umap = mixture(np.stack([4 * np.cos(ang), 4 * np.sin(ang)], 1).tolist(), s=0.6)
    x, heading = np.array([4.0, 0.0]), np.array([0.0, 1.0])
    pts = local_grid(x, BOUNDS, 10.0, 0.5)
    path = greedy_sequence(x, heading, pts, umap.value(pts), BOUNDS, radius=1.0, reach=2.0,
                           max_turn=MAX_TURN, step=1.0, depth=8)
    ends = np.vstack([x, path])
    assert np.hypot(*(ends[-1] - x)) > 3.0  # it moved on along the ring
    assert np.all(np.abs(np.hypot(path[:, 0], path[:, 1]) - 4.0) < 1.5)  # and stayed on it


def test_greedy_sequence_is_none_without_residual():
    pts = local_grid([0.0, 0.0], BOUNDS, 3.0, 1.0)
    assert greedy_sequence([0, 0], [1, 0], pts, np.zeros(len(pts)), BOUNDS, radius=1.0, reach=2.0,
                           max_turn=MAX_TURN, step=1.0, depth=4) is None


def grid_values(umap, n=16):
    north, east = np.linspace(BOUNDS[0], BOUNDS[1], n), np.linspace(BOUNDS[2], BOUNDS[3], n)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    return north, east, umap.value(np.stack([nn.ravel(), ee.ravel()], 1)).reshape(nn.shape)


def test_ergodic_sequence_heads_for_the_mass_and_turns_within_the_limit():
    umap = mixture([[-6.0, -6.0], [-6.0, 6.0]], s=1.5)  # two peaks south; the vehicle heads north
    north, east, vals = grid_values(umap)
    x, heading = np.array([4.0, 0.0]), np.array([1.0, 0.0])
    path = ergodic_sequence(x, heading, north, east, vals, BOUNDS, max_turn=MAX_TURN, step=1.0, length=12.0)
    assert path.shape == (12, 2)
    assert max(turns(x, heading, path)) <= MAX_TURN + 1e-9
    assert path[-1, 0] < x[0] - 2.0  # it turned round toward the southern peaks


def test_ergodic_sequence_is_none_without_residual():
    north, east, vals = grid_values(mixture([[0.0, 0.0]]))
    assert ergodic_sequence([0, 0], [1, 0], north, east, 0 * vals, BOUNDS, max_turn=MAX_TURN, step=1.0,
                            length=4.0) is None


def test_choose_takes_a_sequence_that_sweeps_more_and_names_it():
    """Two peaks that no straight line from the vehicle passes both of (3 m out at 33.75
    degrees, then round a 90-degree bend): a turn-limited sequence through both beats every
    climb and jump, and the choice says which option it took."""
    u = lambda deg: np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
    p1 = 3.0 * u(33.75)
    w4 = p1 + u(78.75)
    p2 = w4 + 2.0 * u(123.75)
    umap = mixture([p1.tolist(), p2.tolist()], s=0.6)
    surface = ResidualMap(umap, CoverageField(BOUNDS, 1.0))
    x, heading = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    along = np.vstack([p1 * k / 3.0 for k in (1, 2, 3)] + [w4] + [w4 + k * u(123.75) for k in range(1, 5)])
    assert max(turns(x, heading, along)) <= MAX_TURN + 1e-9
    kw = dict(swath=2.0, horizon=8.0, max_turn=MAX_TURN, step=1.0, spacing=1.0, climb_length=4.0,
              candidates=np.array([[-8.0, -8.0]]), h_best=float(umap.value(p1[None, :])[0]))
    off = np.array([[0.0, -k * 1.0] for k in range(1, 9)])  # away from both
    plain = choose(surface, x, heading, **kw)
    assert plain.kind in ("climb", "jump")
    picked = choose(surface, x, heading, **kw, sequences={"along": along, "off": off, "none": None})
    assert picked.kind == "along" and np.array_equal(picked.path, along)
    assert not picked.keep_spiral
    assert choose(surface, x, heading, **kw, sequences={"off": off}).kind == plain.kind  # no better: not taken


def test_a_replan_that_takes_the_greedy_sequence_flies_it_turn_limited():
    """Real replans (coverage mode, random 15-Gaussian maps): whenever the policy's choice is
    the greedy sequence, the generator emits exactly its waypoints next, 1 m apart, each turning
    by at most the limit from the committed heading on (the mission layer is not involved)."""
    from companion.maps import random_mixture
    from companion.planner import WaypointGenerator
    from companion.planner.settings import PlannerConfig
    import companion.planner.coverage_policy as cp

    cfg = PlannerConfig(mode="coverage")
    bounds = (-15.0, 15.0, -15.0, 15.0)
    rng = np.random.default_rng(7)
    taken = 0
    for k in range(12):
        gen = WaypointGenerator(random_mixture(15, rng, bounds=bounds), cfg, start=tuple(rng.uniform(-10, 10, 2)))
        flown = [gen.next_waypoint().xy.copy() for _ in range(int(rng.integers(15, 60)))]
        picked = []
        choose = cp.choose
        try:
            cp.choose = lambda *a, **kw: picked.append(choose(*a, **kw)) or picked[-1]
            gen.update_map(random_mixture(15, rng, bounds=bounds), committed=flown[-3:])
        finally:
            cp.choose = choose
        if not picked or picked[0].kind != "greedy":
            continue
        taken += 1
        path = picked[0].path
        out = np.array([gen.next_waypoint().xy for _ in range(len(path))])
        assert np.allclose(out, path)
        heading = flown[-1] - flown[-2]
        assert max(turns(flown[-1], heading, path)) <= math.radians(cfg.replan_max_turn_deg) + 1e-6
        assert np.allclose(np.hypot(*np.diff(np.vstack([flown[-1], path]), axis=0).T), 1.0)
    assert taken >= 1  # the option is taken on some of these maps
