"""The speed profile flies v_des wherever the curve allows it (issue 19): on a circle the arc
speed is nearly V where V^2 kappa is well below the lateral limit, and the lateral acceleration
stays near or below the limit where it is not; the derivative matches a finite difference."""

from __future__ import annotations

import math

import pytest

from companion.follower.bspline import SplinePoint
from companion.follower.speed_profile import speed_profile


def circle_point(radius: float, s: float = 1.0, theta: float = 0.3) -> SplinePoint:
    """A circle of ``radius`` traversed at ``s`` m per unit gamma, at angle ``theta``."""
    w = s / radius
    c, si = math.cos(theta), math.sin(theta)
    return SplinePoint((radius * c, radius * si, 0.0), (-s * si, s * c, 0.0),
                       (-s * w * c, -s * w * si, 0.0), (s * w * w * si, -s * w * w * c, 0.0))


@pytest.mark.parametrize("radius", [60.0, 40.0])
def test_gentle_curves_are_flown_at_v_des(radius):
    v, a = 8.0, 3.0  # x = V^2 / (R a) = 0.36 and 0.53
    v_d, _, q = speed_profile(circle_point(radius), v, max_lateral_acceleration=a)
    assert v_d * q >= 0.97 * v


@pytest.mark.parametrize("radius", [10.0, 5.0])
def test_tight_curves_slow_to_the_lateral_limit(radius):
    v, a = 8.0, 3.0
    v_d, _, q = speed_profile(circle_point(radius), v, max_lateral_acceleration=a)
    speed = v_d * q
    assert speed ** 2 / radius <= a * 1.0001
    assert speed ** 2 / radius >= 0.8 * a  # not slower than needed


def test_derivative_matches_a_finite_difference_on_a_spiral():
    """d v_d / d gamma on a curve whose curvature changes (a point moving in along a spiral)."""
    def point(g):
        r, th = 30.0 - 2.0 * g, 0.2 * g
        # derivatives of (r cos th, r sin th) with r' = -2, th' = 0.2 (exact, r'' = th'' = 0)
        c, s = math.cos(th), math.sin(th)
        w = 0.2
        d1 = (-2.0 * c - r * w * s, -2.0 * s + r * w * c, 0.0)
        d2 = (4.0 * w * s - r * w * w * c, -4.0 * w * c - r * w * w * s, 0.0)
        d3 = (6.0 * w * w * c + r * w ** 3 * s, 6.0 * w * w * s - r * w ** 3 * c, 0.0)
        return SplinePoint((r * c, r * s, 0.0), d1, d2, d3)

    g, h = 3.0, 1e-5
    _, dv, _ = speed_profile(point(g), 8.0, max_lateral_acceleration=3.0)
    vp = speed_profile(point(g + h), 8.0, max_lateral_acceleration=3.0)[0]
    vm = speed_profile(point(g - h), 8.0, max_lateral_acceleration=3.0)[0]
    assert dv == pytest.approx((vp - vm) / (2 * h), rel=1e-4)
