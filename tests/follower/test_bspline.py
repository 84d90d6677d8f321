"""StreamingBSpline: the matrix form of eq. 3.12-3.14 against scipy, streaming, erratum."""

import math

import numpy as np
import pytest
from scipy.interpolate import BSpline

from companion.follower.bspline import StreamingBSpline


def random_spline(rng, n=9):
    pts = rng.uniform(-5, 5, size=(n, 3))
    return StreamingBSpline(pts), pts


def scipy_spline(control_points):
    n = len(control_points)
    knots = np.arange(n + 4, dtype=float) - 3.0  # uniform: segment i is [i, i+1]
    return BSpline(knots, control_points, 3, extrapolate=False)


def test_matrix_form_equals_scipy_bspline_value_and_derivatives():
    rng = np.random.default_rng(1)
    spline, _ = random_spline(rng)
    ctrl = spline.control_points  # the first waypoint entered 3 times
    ref = scipy_spline(ctrl)
    gammas = np.concatenate([rng.uniform(0, spline.gamma_max, 200), np.arange(spline.gamma_max + 1)])
    gammas = np.minimum(gammas, spline.gamma_max - 1e-12)  # scipy's last interval is half-open
    values, d1s, d2s = spline.evaluate_many(gammas)
    for nu, ours in ((0, values), (1, d1s), (2, d2s)):
        np.testing.assert_allclose(ours, ref(gammas, nu), rtol=0, atol=1e-12)
    for g in gammas[:50]:
        pt = spline.evaluate(float(g))
        np.testing.assert_allclose(pt.position, ref(g), rtol=0, atol=1e-12)
        np.testing.assert_allclose(pt.d1, ref(g, 1), rtol=0, atol=1e-12)
        np.testing.assert_allclose(pt.d2, ref(g, 2), rtol=0, atol=1e-12)
        np.testing.assert_allclose(pt.d3, ref(g, 3), rtol=0, atol=1e-9)
        np.testing.assert_allclose(spline.position(float(g)), ref(g), rtol=0, atol=1e-12)


def test_first_waypoint_entered_three_times_and_path_starts_on_it():
    spline = StreamingBSpline([(1.0, 2.0, -1.0), (3.0, 2.0, -1.0), (3.0, 5.0, -1.0)])
    assert spline.num_control_points == 5 and spline.num_waypoints == 3
    assert spline.gamma_max == 2.0  # N - 3
    np.testing.assert_allclose(spline.evaluate(0.0).position, (1.0, 2.0, -1.0), atol=1e-15)
    # Leaving the start, the path heads to the next waypoint (+north).
    d = np.subtract(spline.evaluate(0.05).position, (1.0, 2.0, -1.0))
    assert d[0] > 0 and abs(d[1]) < 1e-3 * d[0] and abs(d[2]) < 1e-15


def test_a_single_waypoint_is_a_point():
    spline = StreamingBSpline([(4.0, -1.0, -2.0)])
    assert spline.gamma_max == 0.0
    pt = spline.evaluate(0.0)
    assert pt.position == (4.0, -1.0, -2.0) and pt.d1 == (0.0, 0.0, 0.0)


def test_appending_keeps_the_flown_part_of_the_path():
    rng = np.random.default_rng(2)
    spline, _ = random_spline(rng, 6)
    g_old = np.linspace(0, spline.gamma_max, 41)
    before = spline.evaluate_many(g_old)[0]
    spline.append((9.0, 9.0, -1.0))
    spline.extend([(10.0, 7.0, -1.0)])
    assert spline.gamma_max == 8.0 - 3.0 + 2.0
    np.testing.assert_allclose(spline.evaluate_many(g_old)[0], before, rtol=0, atol=1e-12)


def test_gamma_is_clamped_to_the_path():
    spline, _ = random_spline(np.random.default_rng(3), 5)
    assert spline.evaluate(-3.0) == spline.evaluate(0.0)
    assert spline.evaluate(99.0) == spline.evaluate(spline.gamma_max)


def test_third_derivative_is_the_slope_of_the_second():
    spline, _ = random_spline(np.random.default_rng(4), 7)
    for g in (0.3, 1.6, 3.2, 4.7):
        h = 1e-5
        fd = (np.array(spline.evaluate(g + h).d2) - np.array(spline.evaluate(g - h).d2)) / (2 * h)
        np.testing.assert_allclose(spline.evaluate(g).d3, fd, atol=1e-6)


@pytest.mark.parametrize("bad", [(math.nan, 0, 0), (0, math.inf, 0), (1, 2), "abc"])
def test_bad_waypoints_are_refused(bad):
    spline = StreamingBSpline([(0.0, 0.0, -1.0)])
    with pytest.raises(ValueError):
        spline.append(bad)
    assert spline.num_waypoints == 1


def test_empty_path_and_nan_gamma_raise():
    with pytest.raises(ValueError, match="no waypoint"):
        StreamingBSpline().evaluate(0.0)
    spline, _ = random_spline(np.random.default_rng(5), 5)
    with pytest.raises(ValueError):
        spline.evaluate(math.nan)
