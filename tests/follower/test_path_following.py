"""PathFollower: eq. 3.36, saturation, anti-windup, the lag and approach extensions."""

import math

import numpy as np
import pytest

from companion.follower.path_following import PathFollower, position_velocity_errors

ZERO = (0.0, 0.0, 0.0)


def test_thesis_gains_by_default_and_pure_pd_terms():
    law = PathFollower()
    assert law.kp == (5.5, 5.5, 4.5) and law.ki == (0.5, 0.5, 0.75) and law.kv == (2.0, 2.0, 1.0)
    u = law.control((0.1, -0.2, 0.05), (0.0, 0.1, -0.1), (0.3, 0.0, 0.0), 0.0)
    expected = (0.3 - 5.5 * 0.1, 5.5 * 0.2 - 2.0 * 0.1, -4.5 * 0.05 + 1.0 * 0.1)
    assert u == pytest.approx(expected, abs=1e-15)


def test_errors_of_eq_332_333():
    e_p, e_v = position_velocity_errors((1, 2, 3), (0.5, 0, 0), (0.5, 2, 2), (0.25, 0.5, 0))
    assert e_p == (0.5, 0.0, 1.0) and e_v == (0.25, -0.5, 0.0)


def test_integral_accumulates_and_acts():
    law = PathFollower()
    e = (0.1, 0.0, -0.1)
    for _ in range(50):
        law.control(e, ZERO, ZERO, 0.02)
    assert law.integral == pytest.approx([0.1, 0.0, -0.1])
    u = law.control(ZERO, ZERO, ZERO, 0.0)
    assert u == pytest.approx((-0.5 * 0.1, 0.0, 0.75 * 0.1))
    law.reset()
    assert law.control(ZERO, ZERO, ZERO, 0.0) == (0.0, 0.0, 0.0)


def test_saturation_and_anti_windup():
    law = PathFollower(max_acceleration=3.0)
    for _ in range(500):
        u = law.control((10.0, -4.0, 2.0), ZERO, ZERO, 0.02)
        assert math.sqrt(sum(c * c for c in u)) == pytest.approx(3.0, rel=1e-12)
        assert law.saturated
    assert law.integral == [0.0, 0.0, 0.0]  # no windup while saturated
    # Direction of the saturated command is that of the unsaturated one.
    raw = np.array([-55.0, 22.0, -9.0])
    assert np.allclose(np.array(u) / 3.0, raw / np.linalg.norm(raw))


def test_integral_is_bounded():
    law = PathFollower(integral_limit=0.2, max_acceleration=1e6)
    for _ in range(10_000):
        law.control((1.0, 1.0, 1.0), ZERO, ZERO, 0.02)
    assert max(abs(v) for v in law.integral) == pytest.approx(0.2)


def test_lag_terms():
    tau = 0.1
    law = PathFollower(lag=(tau, tau, 0.05))
    e_p, e_v, e_a = (0.1, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, 0.3)
    u = law.control(e_p, e_v, ZERO, 0.0, e_a)
    assert u[0] == pytest.approx(-(5.5 + tau * 0.5) * 0.1)
    assert u[1] == pytest.approx(-(2.0 + tau * 5.5) * 0.2)
    assert u[2] == pytest.approx(-0.05 * 1.0 * 0.3)


def test_approach_speed_limits_the_position_term_far_away_only():
    near = PathFollower(approach_speed=1.0)
    plain = PathFollower()
    small = (0.05, 0.02, 0.0)
    assert near.control(small, ZERO, ZERO, 0.0) == pytest.approx(plain.control(small, ZERO, ZERO, 0.0))
    far = PathFollower(approach_speed=1.0, max_acceleration=100.0)
    u = far.control((10.0, 0.0, 0.0), ZERO, ZERO, 0.02)
    assert u[0] == pytest.approx(-2.0 * 1.0)  # -Kv * approach_speed
    assert far.integral == [0.0, 0.0, 0.0]  # no integration outside the linear region


def test_nan_refused():
    law = PathFollower()
    with pytest.raises(ValueError):
        law.control((math.nan, 0, 0), ZERO, ZERO, 0.02)
    with pytest.raises(ValueError):
        law.control(ZERO, ZERO, ZERO, math.nan)
    with pytest.raises(ValueError):
        PathFollower(kp=(1.0, math.nan, 1.0))
