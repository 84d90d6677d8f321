"""Issue 13: ``Follower.tick`` (``FastTick``) equals ``Follower.tick_reference`` (each part
through its class) on random paths, poses and configurations, and the restructured parts
equal the forms they replace."""

import math

import numpy as np
import pytest

import companion.follower.fast_tick as fast_tick_module
from companion.config import FollowerConfig
from companion.follower import BrakingEnvelope, Follower, StreamingBSpline
from companion.follower.yaw import YawPlanner
from testkit.point_mass import LaggedPointMass

DT = 0.02
TOL = 1e-9


def _random_path(rng, n):
    """A random walk of waypoints, with repeated points and reversals now and then."""
    steps = rng.normal(0.0, 1.2, (n, 3)) * np.array([1.0, 1.0, 0.25])
    for k in rng.choice(n, size=max(1, n // 10), replace=False):
        steps[k] = 0.0 if rng.random() < 0.5 else -steps[k - 1]
    return np.cumsum(steps, axis=0) + np.array([0.0, 0.0, -2.0])


CONFIGS = [
    {},
    {"curvature_gain": 0.3},
    {"identify": True},
    {"v_des": 2.0, "max_lateral_acceleration": 1.0},
    {"approach_speed": 0.0, "drag_estimator": False},
    {"command_delay_s": 0.0},
    {"inner_loop_tau_s": 0.0, "thrust_tau_s": 0.0},
    {"thesis": True},
]


def _flat(cmd):
    out = []
    for x in cmd:
        out.extend(x if isinstance(x, tuple) else (x,))
    return np.array(out, dtype=float)


def _make(cfg_kw, yaw):
    kw = dict(cfg_kw)
    cfg = FollowerConfig.thesis_law() if kw.pop("thesis", False) else FollowerConfig(**kw)
    planner = YawPlanner(mode="path", max_rate_deg_s=60.0) if yaw else None
    return Follower(cfg, mass_kg=1.3, hover_thrust=0.45, yaw_planner=planner)


@pytest.mark.parametrize("case", range(len(CONFIGS) * 2))
def test_fast_tick_equals_the_reference_on_random_paths_and_poses(case, monkeypatch):
    cfg_kw = CONFIGS[case % len(CONFIGS)]
    rng = np.random.default_rng(1000 + case)
    handed_over = []  # ticks the fast path gave to the reference
    ref = fast_tick_module.reference_tick

    def counting(f, *args):
        handed_over.append(1)
        return ref(f, *args)

    monkeypatch.setattr(fast_tick_module, "reference_tick", counting)
    fast, slow = _make(cfg_kw, yaw=case >= len(CONFIGS)), _make(cfg_kw, yaw=case >= len(CONFIGS))
    wps = _random_path(rng, 40)
    first = 12
    for f in (fast, slow):
        f.extend(wps[:first])
    veh = LaggedPointMass(position=wps[0] + rng.normal(0.0, 0.5, 3), mass=1.3, hover_thrust=0.5)
    appended, ticks, worst = first, 1500, 0.0
    for k in range(ticks):
        if k == 300:  # an autopilot hand-over in flight
            for f in (fast, slow):
                f.begin_handover(0.5, (0.99, 0.05, -0.05, 0.1), blend_s=0.6)
        if k == 900:  # a reset keeps the path and the learned values
            for f in (fast, slow):
                f.reset()
        if k % 40 == 0 and appended < len(wps) and rng.random() < 0.8:  # streaming, with gaps
            for f in (fast, slow):
                f.append_waypoint(wps[appended])
            appended += 1
        p = veh.position + rng.normal(0.0, 0.02, 3)
        v = veh.velocity + rng.normal(0.0, 0.05, 3)
        acc = (veh.acceleration + rng.normal(0.0, 0.1, 3)).tolist() if k % 2 else None
        dt = 0.0 if k == 0 else DT * (1.0 + 0.3 * rng.uniform(-1.0, 1.0))
        a = fast.tick(dt, p.tolist(), v.tolist(), acc)
        b = slow.tick_reference(dt, p.tolist(), v.tolist(), acc)
        fa, fb = _flat(a), _flat(b)
        assert fa.shape == fb.shape
        worst = max(worst, float(np.max(np.abs(fa - fb))))
        assert np.allclose(fa, fb, rtol=0.0, atol=TOL), (k, a, b)
        veh.command(b.quaternion, b.thrust)
        veh.step(dt)
    assert worst <= TOL
    assert fast.gamma == pytest.approx(slow.gamma, abs=TOL)
    assert fast.hover_thrust == pytest.approx(slow.hover_thrust, abs=TOL)
    assert np.allclose(fast.law.integral, slow.law.integral, atol=TOL)
    assert fast.inner_loop[:3] == pytest.approx(slow.inner_loop[:3], abs=TOL)
    if cfg_kw.get("thesis"):
        assert len(handed_over) == ticks  # the thesis law is the reference's
    else:  # the restructured path carries the flight, not the hand-over to the reference
        assert len(handed_over) < 0.25 * ticks


def test_fast_and_reference_ticks_may_alternate():
    rng = np.random.default_rng(7)
    wps = _random_path(rng, 30)
    mixed, slow = _make({}, yaw=False), _make({}, yaw=False)
    for f in (mixed, slow):
        f.extend(wps)
    veh = LaggedPointMass(position=wps[0], mass=1.3, hover_thrust=0.45)
    for k in range(800):
        p, v = veh.position.tolist(), veh.velocity.tolist()
        a = (mixed.tick if rng.random() < 0.5 else mixed.tick_reference)(0.0 if k == 0 else DT, p, v)
        b = slow.tick_reference(0.0 if k == 0 else DT, p, v)
        assert np.allclose(_flat(a), _flat(b), rtol=0.0, atol=TOL), k
        veh.command(b.quaternion, b.thrust)
        veh.step(DT)


def test_the_cached_braking_check_equals_limit_exactly():
    rng = np.random.default_rng(3)
    for trial in range(20):
        sp = StreamingBSpline(_random_path(rng, 8))
        decel = float(rng.uniform(0.3, 3.0))
        v_des = float(rng.uniform(0.3, 3.0))
        a = BrakingEnvelope(sp, v_des, decel, 0.2 * (trial % 2), 2.5)
        b = BrakingEnvelope(sp, v_des, decel, 0.2 * (trial % 2), 2.5)
        for _ in range(3):  # the path grows while it is flown
            gammas = np.sort(rng.uniform(0.0, sp.gamma_max, 300))
            for g in gammas:
                assert a.limit(float(g)) == b.limit_cached(float(g))
            sp.append(sp.last_waypoint + rng.normal(0.0, 1.0, 3))
        sp.clear()
        a.reset()
        b.reset()
        sp.extend(_random_path(rng, 6))
        for g in rng.uniform(0.0, sp.gamma_max, 50):
            assert a.limit(float(g)) == b.limit_cached(float(g))


def test_the_fast_tick_refuses_non_finite_input_like_the_reference():
    fol = _make({}, yaw=False)
    fol.extend([(0.0, 0.0, -1.0), (1.0, 0.0, -1.0), (2.0, 1.0, -1.0), (3.0, 1.0, -1.0)])
    fol.tick(0.0, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0))
    for bad in ((math.nan, 0.0, -1.0), (0.0, math.inf, -1.0)):
        with pytest.raises(ValueError, match="position_ned"):
            fol.tick(DT, bad, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="dt"):
        fol.tick(-1.0, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0))


def test_append_samples_the_completed_segment_and_the_tick_samples_none():
    rng = np.random.default_rng(11)
    wps = _random_path(rng, 25)
    fol = _make({}, yaw=False)
    env = fol.target._envelope
    fol.extend(wps[:5])
    assert len(env._segments) == fol.spline.num_control_points - 3  # every complete segment
    veh = LaggedPointMass(position=wps[0], mass=1.3, hover_thrust=0.45)
    nxt = 5
    for k in range(1500):
        before = len(env._segments)
        cmd = fol.tick(0.0 if k == 0 else DT, veh.position.tolist(), veh.velocity.tolist())
        assert len(env._segments) == before  # nothing sampled on the control path
        veh.command(cmd.quaternion, cmd.thrust)
        veh.step(DT)
        if fol.remaining_segments < 3.0 and nxt < len(wps):
            fol.append_waypoint(wps[nxt])
            nxt += 1
    assert nxt > 15 and fol.gamma > 10.0  # the streaming went on
    lazy = BrakingEnvelope(fol.spline, env.v_des, env.a, env.curvature_gain,
                           env.max_lateral_acceleration)
    for g in rng.uniform(0.0, fol.gamma_max, 200):  # the same envelope as sampled lazily
        assert lazy.limit(float(g)) == env.limit(float(g))
    far = BrakingEnvelope(fol.spline, 0.7, 1.0)
    far.prepare(3)  # not the next segment: left to limit()
    assert far._segments == []
    far.prepare(0)
    assert len(far._segments) == 1
