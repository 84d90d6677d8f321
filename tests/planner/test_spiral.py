"""States 3 and 4: the least-squares fit (eq. 3.20–3.23) and the CLV spiral (eq. 3.24–3.25)."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner.spiral import ClvSpiral, SpiralShape, StadiumSpiral, fit_cell, fit_quadratic, spiral_shape


class QuadraticMap:
    """h = x^T Q x + d x + e y + f around an offset point (a map with only ``value``)."""

    def __init__(self, Q, lin=(0.0, 0.0), f=5.0, origin=(0.0, 0.0)):
        self.Q, self.lin, self.f, self.origin = np.asarray(Q, float), np.asarray(lin, float), f, np.asarray(origin, float)

    def value(self, xy):
        d = np.asarray(xy, float) - self.origin
        return np.einsum("...i,ij,...j->...", d, self.Q, d) + d @ self.lin + self.f


def _angle_diff(a, b):
    """Difference of two axis angles modulo pi, in [0, pi/2]."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


@pytest.mark.parametrize("V,Dr", [(1.0, 2.0), (0.5, 1.0), (2.0, 3.0)])
def test_spiral_points_are_V_apart_and_turns_add_Dr(V, Dr):
    sp = ClvSpiral((3.0, -2.0), SpiralShape(1.0, 1.0, 0.0, False), speed=V, radius_step=Dr)
    pts = sp.points(np.arange(0, 400))
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.all(np.abs(steps[3:] - V) <= 0.01 * V), steps[:10]
    # theta(gamma) = 2 pi n  ->  gamma_n = pi n^2 Dr / V; r there is n Dr
    for n in range(1, 6):
        gamma_n = math.pi * n * n * Dr / V
        assert sp.angle(gamma_n) == pytest.approx(2 * math.pi * n)
        assert sp.radius(gamma_n) == pytest.approx(n * Dr)
        p = sp.point(gamma_n)
        assert np.linalg.norm(p - sp.center) == pytest.approx(n * Dr)
        assert p[1] == pytest.approx(sp.center[1], abs=1e-9)  # back on the start direction


def test_elliptic_spiral_scales_and_rotates():
    shape = SpiralShape(2.0, 0.5, math.pi / 6, True)
    sp = ClvSpiral((0.0, 0.0), shape)
    g = math.pi * 9 * 2.0  # theta = 2 pi * 3: on the major axis
    p = sp.point(g)
    assert np.linalg.norm(p) == pytest.approx(2.0 * sp.radius(g))
    assert math.atan2(p[1], p[0]) == pytest.approx(math.pi / 6)
    assert np.allclose(sp.points([g])[0], p)


@pytest.mark.parametrize("alpha", [0.0, 0.4, -1.0, 1.3])
def test_fit_recovers_known_quadratic_exactly(alpha):
    # -Q = R diag(l1, l2) R^T with l1 < l2
    l1, l2 = 0.25, 1.0
    R = np.array([[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]])
    Q = -(R @ np.diag([l1, l2]) @ R.T)
    umap = QuadraticMap(Q, lin=(0.3, -0.2), f=7.0, origin=(1.0, 2.0))
    fit = fit_quadratic(umap, (1.0, 2.0), 5, 0.1)
    assert np.allclose(fit.Q, Q, atol=1e-9)
    assert fit.d == pytest.approx(0.3, abs=1e-9) and fit.e == pytest.approx(-0.2, abs=1e-9)
    assert fit.f == pytest.approx(7.0)
    a, b = 1 / math.sqrt(l1), 1 / math.sqrt(l2)
    s = math.sqrt(a * b)
    assert fit.shape.elliptic
    assert fit.shape.a == pytest.approx(a / s) and fit.shape.b == pytest.approx(b / s)
    assert fit.shape.a * fit.shape.b == pytest.approx(1.0)
    assert _angle_diff(fit.shape.alpha, alpha) < 1e-9
    # the maximum of this quadratic is 0.5 (-Q)^-1 [d, e] from the origin: inside the window?
    stationary = np.linalg.solve(-2 * Q, [0.3, -0.2])
    if np.all(np.abs(stationary) <= 0.5):
        assert np.allclose(fit.center, np.array([1.0, 2.0]) + stationary)
    else:
        assert np.allclose(fit.center, [1.0, 2.0])


def test_fit_of_saddle_or_valley_gives_circle():
    assert spiral_shape([[1.0, 0.0], [0.0, -1.0]]) == SpiralShape(1.0, 1.0, 0.0, False)
    fit = fit_quadratic(QuadraticMap([[0.5, 0.0], [0.0, 0.2]]), (0.0, 0.0))
    assert not fit.shape.elliptic and fit.shape.a == fit.shape.b == 1.0
    assert np.allclose(fit.center, [0.0, 0.0])


@pytest.mark.parametrize("theta_deg", [0.0, 30.0, 75.0, -50.0])
def test_fit_of_anisotropic_gaussian_peak_within_5_degrees(theta_deg):
    th = math.radians(theta_deg)
    R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    cov = R @ np.diag([4.0, 1.0]) @ R.T  # wide along theta
    gm = GaussianMixture([1.0], [[2.0, -1.0]], [cov])
    fit = fit_quadratic(gm, (2.05, -0.97), 5, fit_cell(gm, 0.1))
    assert fit.shape.elliptic
    assert math.degrees(_angle_diff(fit.shape.alpha, th)) < 5.0
    assert fit.shape.a > fit.shape.b
    assert fit.shape.a / fit.shape.b == pytest.approx(2.0, rel=0.05)  # sqrt of the variance ratio
    assert np.linalg.norm(fit.center - [2.0, -1.0]) < 0.02


def test_fit_cell_is_grid_resolution_on_a_raster():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 1.0]], bounds=(-8, 8, -8, 8))
    grid = gm.discretize(0.25)
    assert fit_cell(grid, 0.1) == 0.25 and fit_cell(gm, 0.1) == 0.1
    fit = fit_quadratic(grid, (0.1, 0.1), 5, fit_cell(grid, 0.1))
    assert fit.shape.elliptic and _angle_diff(fit.shape.alpha, 0.0) < math.radians(5)


# -- coverage mode's stadium spiral ---------------------------------------------------------------
def _ring_crossings(sp, n_points, direction):
    """Distances from the core of the points where the spiral crosses the half-line from the
    core's nearest point along ``direction`` (local frame), in order."""
    pts = sp.points(np.arange(n_points))
    d = (pts - sp.center) @ sp._rot  # local (major, minor)
    u = np.asarray(direction, float) / np.linalg.norm(direction)
    out = []
    for p, q in zip(d[:-1], d[1:]):
        # a ray from the origin (circle) or from the segment's end/middle: use the support
        # point of the segment in that direction
        base = np.array([sp.half_length * np.sign(u[0]) if abs(u[0]) > 1e-9 else 0.0, 0.0])
        n = np.array([-u[1], u[0]])
        sp_, sq = (p - base) @ n, (q - base) @ n
        if sp_ * sq < 0 or (sp_ == 0 and sq != 0):
            t = sp_ / (sp_ - sq)
            x = p + t * (q - p) - base
            if x @ u > 0:
                out.append(float(x @ u))
    return np.array(out)


@pytest.mark.parametrize("half_length", [0.0, 1.5, 4.0])
@pytest.mark.parametrize("V,Dr", [(1.0, 2.0), (0.5, 1.0)])
def test_stadium_spiral_points_are_V_apart_and_rings_Dr_apart_everywhere(half_length, V, Dr):
    shape = SpiralShape(2.0, 0.5, 0.7, True)
    sp = StadiumSpiral((3.0, -2.0), shape, half_length, speed=V, radius_step=Dr)
    n = 600
    pts = sp.points(np.arange(n))
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.all(steps <= V * (1 + 1e-9))  # V of arc length: chords are never longer
    far = np.array([sp.radius(g) for g in range(1, n)]) >= 2 * V
    assert np.all(steps[far] >= 0.97 * V)  # and within 3 % of V off the innermost ring
    # rings cross every ray from the core Dr apart: the major axis, the minor axis, diagonals
    for direction in [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1)]:
        r = _ring_crossings(sp, n, direction)
        assert len(r) >= 4, direction
        # (crossings of the polyline through the points; the innermost ring is the most bent)
        assert np.allclose(np.diff(r[1:]), Dr, rtol=0.02, atol=0.02 * Dr), (direction, r)
    a, b = sp.semi_axes_at(n - 1)
    assert a == pytest.approx(half_length + sp.radius(n - 1)) and b == pytest.approx(sp.radius(n - 1))
    assert sp.extent(n - 1) == pytest.approx(a)


def test_stadium_spiral_without_core_is_the_archimedean_clv_spiral():
    sp = StadiumSpiral((1.0, 1.0), SpiralShape(1.0, 1.0, 0.0, False), 0.0, speed=1.0, radius_step=2.0)
    clv = ClvSpiral((1.0, 1.0), SpiralShape(1.0, 1.0, 0.0, False), speed=1.0, radius_step=2.0)
    for g in range(1, 200):
        assert np.linalg.norm(sp.point(g) - [1.0, 1.0]) == pytest.approx(sp.radius(g))
    for turn in range(3, 7):
        # the CLV spiral's radius is the area approximation of the same curve: turn * Dr after
        # about pi turn^2 Dr / V metres
        g = math.pi * turn * turn * 2.0
        assert sp.radius(g) == pytest.approx(clv.radius(g), rel=0.03)
    assert np.allclose(sp.point(0), [1.0, 1.0])


def test_stadium_spiral_runs_along_the_major_axis_and_core_point_is_nearest():
    sp = StadiumSpiral((0.0, 0.0), SpiralShape(2.0, 0.5, math.pi / 2, True), 3.0, speed=1.0, radius_step=2.0)
    # the run out from the centre goes along the major axis (here: east)
    assert np.allclose(sp.point(2.0), [0.0, 2.0], atol=1e-9)
    assert np.allclose(sp.core_point([5.0, 1.0]), [0.0, 1.0])
    assert np.allclose(sp.core_point([0.0, -9.0]), [0.0, -3.0])
    with pytest.raises(ValueError):
        StadiumSpiral((0.0, 0.0), SpiralShape(1.0, 1.0, 0.0, False), -1.0)
