"""VirtualTarget: sigma (eq. 3.28), speed profile (3.31), gamma saturation (erratum of 3.30)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.follower.bspline import StreamingBSpline
from companion.follower.virtual_target import VirtualTarget, sigma, speed_profile


def test_sigma_is_one_at_zero_error():
    assert sigma(0.0, 2.0) == pytest.approx(1.0, abs=1e-15)


@given(e=st.floats(0.0, 1e6), c=st.floats(0.1, 10.0))
def test_sigma_in_open_zero_one(e, c):
    s = sigma(e, c)
    assert 0.0 < s <= 1.0


def test_sigma_decreases_with_the_error_and_matches_the_formula():
    es = np.linspace(0.0, 5.0, 51)
    vals = [sigma(e, 2.0) for e in es]
    assert all(a >= b for a, b in zip(vals, vals[1:]))
    e = 1.3
    expected = 1 + 1 / (1 + math.exp(e**2 - 2)) - 1 / (1 + math.exp(-2))
    assert sigma(e, 2.0) == pytest.approx(expected, rel=1e-14)


def straight(n=8, spacing=1.5):
    return StreamingBSpline([(spacing * k, 0.0, -1.0) for k in range(n)])


def test_speed_on_a_straight_path_is_v_des():
    spline = straight(spacing=1.5)
    target = VirtualTarget(spline, v_des=0.7)  # thesis: no ramp, no limits
    dt = 0.02
    target.advance(dt, 0.0)
    x0 = target.reference().position[0]
    for _ in range(200):
        target.advance(dt, 0.0)
    # Middle segments of equally spaced waypoints: ||p'|| = spacing, so 0.7 m/s exactly.
    assert target.gamma > 2.0
    s = target.state
    speed = math.hypot(*s.point.d1) * s.gamma_dot
    assert speed == pytest.approx(0.7, rel=1e-12)
    assert target.reference().position[0] - x0 == pytest.approx(0.7 * 200 * dt, rel=0.02)


def test_dv_d_is_the_derivative_of_v_d():
    rng = np.random.default_rng(7)
    spline = StreamingBSpline(rng.uniform(-3, 3, size=(8, 3)))
    for gain, alat in ((0.0, 0.0), (0.4, 0.0), (0.0, 1.5), (0.3, 2.0)):
        for g in (0.7, 2.3, 3.6, 4.4):
            v, dv, _ = speed_profile(spline.evaluate(g), 0.9, gain, alat)
            h = 1e-6
            vp = speed_profile(spline.evaluate(g + h), 0.9, gain, alat)[0]
            vm = speed_profile(spline.evaluate(g - h), 0.9, gain, alat)[0]
            assert dv == pytest.approx((vp - vm) / (2 * h), rel=1e-5, abs=1e-7)


def test_curvature_gain_and_lateral_limit_slow_the_target_on_curves():
    spline = StreamingBSpline([(0, 0, -1), (1, 0, -1), (1, 1, -1), (0, 1, -1), (0, 2, -1)])
    pt = spline.evaluate(1.5)
    base = speed_profile(pt, 2.0)[0]
    assert speed_profile(pt, 2.0, curvature_gain=0.5)[0] < base
    v_lat = speed_profile(pt, 2.0, max_lateral_acceleration=1.0)[0]
    assert v_lat < base
    q = math.hypot(*pt.d1)
    c = np.cross(pt.d1, pt.d2)
    kappa = np.linalg.norm(c) / q**3
    assert (v_lat * q) ** 2 * kappa <= 1.0 + 1e-9  # the lateral acceleration stays within 1 m/s^2


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    v_des=st.floats(0.1, 5.0),
    dts=st.lists(st.floats(0.0, 0.5), min_size=1, max_size=60),
    appends=st.integers(0, 3),
)
def test_gamma_never_passes_gamma_max(seed, v_des, dts, appends):
    rng = np.random.default_rng(seed)
    spline = StreamingBSpline(rng.uniform(-4, 4, size=(int(rng.integers(1, 6)), 3)))
    target = VirtualTarget(spline, v_des=v_des, start_acceleration=float(rng.uniform(0, 3)))
    for k, dt in enumerate(dts):
        state = target.advance(dt, float(rng.uniform(0, 3)))
        assert 0.0 <= state.gamma <= spline.gamma_max
        assert state.waiting_at_end == (state.gamma >= spline.gamma_max)
        assert math.isfinite(state.gamma_dot) and math.isfinite(state.gamma_ddot)
        if appends and k % 10 == 5:
            spline.append(rng.uniform(-4, 4, size=3))
            appends -= 1


def test_waits_at_the_end_and_resumes_when_waypoints_arrive():
    spline = straight(n=4)
    target = VirtualTarget(spline, v_des=1.0)
    for _ in range(400):
        target.advance(0.02, 0.0)
    assert target.waiting_at_end and target.gamma == spline.gamma_max
    assert target.remaining_segments == 0.0
    assert target.state.gamma_dot == 0.0
    spline.append((6.0, 0.0, -1.0))
    assert target.remaining_segments == pytest.approx(1.0)
    target.advance(0.02, 0.0)
    target.advance(0.02, 0.0)
    assert not target.waiting_at_end and target.gamma > spline.gamma_max - 1.0


def test_a_repeated_waypoint_cannot_make_the_target_jump():
    pts = [(0, 0, -1), (1, 0, -1)] + [(2, 0, -1)] * 4 + [(3, 0, -1), (4, 0, -1)]
    spline = StreamingBSpline(pts)
    target = VirtualTarget(spline, v_des=0.7, max_gamma_step=1.0)
    prev = target.advance(0.02, 0.0).gamma
    for _ in range(600):
        g = target.advance(0.02, 0.0).gamma
        assert g - prev <= 1.0 + 1e-12
        prev = g


def test_slow_down_with_the_error():
    spline = straight()
    near, far = VirtualTarget(spline, v_des=0.7), VirtualTarget(spline, v_des=0.7)
    for _ in range(30):
        near.advance(0.02, 0.0)
        far.advance(0.02, 1.5)
    assert far.gamma < near.gamma
    assert far.state.gamma_dot == pytest.approx(sigma(1.5, 2.0) * far.state.v_d, rel=1e-12)
    assert near.state.gamma_dot == pytest.approx(near.state.v_d, rel=1e-12)


def test_start_ramp_limits_the_target_acceleration():
    spline = straight()
    target = VirtualTarget(spline, v_des=2.0, start_acceleration=1.0)
    speeds = []
    for _ in range(150):
        s = target.advance(0.02, 0.0)
        speeds.append(s.speed)
    steps = np.diff(speeds)
    assert steps.max() <= 1.0 * 0.02 + 1e-9
    assert speeds[-1] == pytest.approx(2.0, rel=1e-6)


def test_end_braking_stops_on_the_last_point_without_overshoot():
    spline = straight(n=6)
    target = VirtualTarget(spline, v_des=1.0, braking_deceleration=1.0)
    speeds = []
    for _ in range(500):
        s = target.advance(0.02, 0.0)
        speeds.append(s.speed)
    assert target.waiting_at_end and speeds[-1] == 0.0
    top = int(np.argmax(np.array(speeds) > 0.999))
    assert top < 100  # the thesis start: full speed at once
    # From full speed to rest at ~1 m/s^2 (the last step to gamma_max is at most 2 a dt).
    assert max(np.abs(np.diff(speeds[top:]))) <= 2.0 * 1.0 * 0.02 + 1e-9
    assert len(speeds) - top - speeds.count(0.0) >= 0.9 * (1.0 / 1.0) / 0.02


def test_reference_acceleration_is_the_derivative_of_the_reference_velocity():
    """Eq. 3.35: with gamma_dot = v_d(gamma), d/dt (p_d' v_d) = h(gamma) v_d(gamma)."""
    rng = np.random.default_rng(11)
    pts = np.cumsum(rng.uniform(0.5, 1.5, size=(9, 3)) * [1, 1, 0], axis=0)
    spline = StreamingBSpline(pts)
    target = VirtualTarget(spline, v_des=0.8, curvature_gain=0.3)
    dt = 1e-4
    for _ in range(20000):
        target.advance(dt, 0.0)
    v0 = np.array(target.reference().velocity)
    h = np.array(target.state.h) * target.state.v_d
    acc = np.array(target.reference().acceleration)
    target.advance(dt, 0.0)
    v1 = np.array(target.reference().velocity)
    np.testing.assert_allclose(h, acc, atol=1e-12)
    np.testing.assert_allclose((v1 - v0) / dt, acc, rtol=2e-3, atol=2e-3)


def test_bad_inputs_raise():
    target = VirtualTarget(straight(), v_des=0.7)
    with pytest.raises(ValueError):
        target.advance(math.nan, 0.0)
    with pytest.raises(ValueError):
        target.advance(0.02, math.inf)
    with pytest.raises(ValueError):
        VirtualTarget(straight(), v_des=-1.0)


def test_brakes_to_a_stop_on_a_corner_made_by_a_repeated_waypoint():
    pts = [(0, 0, -1), (1, 0, -1), (2, 0, -1), (2, 0, -1), (2, 0, -1), (2, 1, -1), (2, 2, -1)]
    spline = StreamingBSpline(pts)
    target = VirtualTarget(spline, v_des=2.0, braking_deceleration=1.0, start_acceleration=1.0,
                           max_lateral_acceleration=2.0)
    corner = 4.0  # the knot where the three copies meet: p_d' = 0 and the path turns 90 deg
    assert spline.evaluate(corner).d1 == pytest.approx((0.0, 0.0, 0.0), abs=1e-15)
    near = []
    for _ in range(1000):
        s = target.advance(0.02, 0.0)
        if math.dist(s.point.position, (2.0, 0.0, -1.0)) < 0.05:
            near.append(s.speed)
    assert near and min(near) < 0.25  # from 2 m/s it (almost) stops on the corner
    assert target.waiting_at_end  # and carries on to the end


def test_brakes_before_a_tight_turn():
    # A straight approach, then a 1 m-radius-ish turn: at 3 m/s the turn allows ~1.4 m/s.
    straight_in = [(float(x), 0.0, -1.0) for x in range(-8, 1)]
    turn = [(1.0, 0.5, -1.0), (1.2, 1.5, -1.0), (0.8, 2.5, -1.0), (0.0, 3.0, -1.0)]
    spline = StreamingBSpline(straight_in + turn)
    fast = VirtualTarget(spline, v_des=3.0, max_lateral_acceleration=2.0, braking_deceleration=1.0)
    blind = VirtualTarget(spline, v_des=3.0, max_lateral_acceleration=2.0)
    speeds = {id(fast): [], id(blind): []}
    for tgt in (fast, blind):
        prev = None
        for _ in range(2000):
            s = tgt.advance(0.01, 0.0)
            if prev is not None and not s.waiting_at_end:
                speeds[id(tgt)].append((s.gamma, s.speed))
            prev = s
    # Deceleration of the target's arc speed on the way into the turn (per 10 ms tick),
    # leaving out the last few ticks (the stop on the end of the path).
    f = np.array([v for _, v in speeds[id(fast)]])[:-5]
    b = np.array([v for _, v in speeds[id(blind)]])[:-5]
    assert np.max(-np.diff(f)) <= 1.0 * 0.01 * 1.2  # ~1 m/s^2: it braked ahead of the turn
    assert np.max(-np.diff(b)) >= 2.5 * 0.01  # the local profile alone drops much faster
    assert f.min() < 1.6 and b.min() < 1.6  # both fly the turn within the lateral limit
