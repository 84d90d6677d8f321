"""States 3 and 4: the least-squares fit (eq. 3.20–3.23) and the CLV spiral (eq. 3.24–3.25)."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner.spiral import ClvSpiral, SpiralShape, fit_cell, fit_quadratic, spiral_shape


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
