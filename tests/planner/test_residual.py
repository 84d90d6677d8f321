"""Coverage mode's residual map: a smooth coverage field and h * (1 - c) with the map interface."""

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.planner import HybridOptimizer
from companion.planner.residual import CoverageField, ResidualMap
from companion.planner.spiral import fit_quadratic


@pytest.fixture
def gm():
    return GaussianMixture.from_std([1.0], [[1.0, -1.0]], [[1.5, 2.0]], bounds=(-10, 10, -10, 10))


def _field(segments, r=1.0):
    f = CoverageField((-10, 10, -10, 10), r)
    for p, q in segments:
        f.add_segment(p, q)
    return f


def test_segments_are_invisible_until_commit():
    f = _field([((0, 0), (3, 0))])
    assert f.pending == 1 and f.evaluate([1.5, 0.0]) == 0.0
    f.commit()
    assert f.pending == 0 and f.evaluate([1.5, 0.0]) == pytest.approx(1.0)


def test_field_is_one_inside_zero_outside_in_between_near_the_edge():
    f = _field([((0, 0), (3, 0))])
    f.commit()
    r, s = f.radius, f.cell
    inside = np.array([[x, y] for x in np.linspace(0, 3, 7) for y in np.linspace(-(r - s), r - s, 5)])
    assert np.all(f.evaluate(inside) > 0.8)
    assert np.all(f.evaluate(np.array([[x, 0.0] for x in np.linspace(0.5, 2.5, 5)])) > 0.99)
    assert np.all(f.evaluate(np.array([[0.0, 0.0], [3.0, 0.0]])) > 0.9)  # the rounded ends
    outside = np.array([[1.5, r + 2 * s], [-r - 2 * s, 0.0], [1.5, -5.0], [8.0, 8.0]])
    assert np.all(f.evaluate(outside) == 0.0)
    c = f.evaluate(np.array([[1.5, y] for y in np.linspace(-3, 3, 61)]))
    assert np.all((c >= 0) & (c <= 1))
    assert 0.1 < f.evaluate([1.5, r]) < 0.9
    widths = []
    for y0 in np.linspace(0.0, s, 8, endpoint=False):  # swaths at every alignment with the nodes
        g = _field([((0, y0), (3, y0))])
        g.commit()
        ys = np.linspace(-3, 3, 6001)
        widths.append(g.evaluate(np.stack([np.full_like(ys, 1.5), ys + y0], -1)).sum() * (ys[1] - ys[0]))
    assert np.all(np.abs(np.array(widths) - 2 * r) <= s + 1e-6)
    assert np.mean(widths) == pytest.approx(2 * r, abs=s / 4)


def test_field_derivatives_match_finite_differences():
    f = _field([((0, 0), (2, 1)), ((2, 1), (2, 3))])
    f.commit()
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1.5, 3.5, size=(40, 2))
    c, g, H = f.evaluate(pts, 2)
    eps = 1e-5
    for i, e in enumerate(np.eye(2)):
        cp, gp = f.evaluate(pts + eps * e, 1)
        cm, gm_ = f.evaluate(pts - eps * e, 1)
        assert np.allclose((cp - cm) / (2 * eps), g[:, i], atol=1e-5)
        assert np.allclose((gp - gm_) / (2 * eps), H[:, :, i], atol=1e-3)
    for p in pts:  # the fast single-point path agrees with the vectorized one
        q = f.point(p)
        cv, gv, Hv = f.evaluate(p, 2)
        if q is None:
            assert cv == 0 and np.all(gv == 0)
        else:
            assert q[0] == pytest.approx(float(cv)) and np.allclose(q[1], gv) and np.allclose(q[2], Hv)


def test_residual_equals_base_where_uncovered_and_vanishes_where_covered(gm):
    f = _field([((1, -1), (1, -1))])
    res = ResidualMap(gm, f)
    x = np.array([0.8, -0.7])
    assert res.value(x) == pytest.approx(gm.value(x))
    assert np.allclose(res.gradient(x), gm.gradient(x))
    assert np.allclose(res.second_differences(x, 0.1), gm.second_differences(x, 0.1))
    f.commit()
    assert res.value([1.0, -1.0]) < 0.15 * gm.value([1.0, -1.0])  # a lone disc, cell = r
    far = np.array([5.0, 5.0])
    assert res.value(far) == pytest.approx(gm.value(far))
    vals = res.value(np.random.default_rng(0).uniform(-10, 10, (200, 2)))
    assert np.all(vals >= 0)


def test_residual_derivatives_match_finite_differences(gm):
    f = _field([((0, -3), (2, 1))])
    f.commit()
    res = ResidualMap(gm, f)
    eps = 1e-5
    for x in np.random.default_rng(2).uniform(-3, 4, size=(25, 2)):
        h, g, H = res.value_gradient_hessian(x)
        assert h == pytest.approx(float(res.value(x)))
        num_g = np.array([(res.value(x + eps * e) - res.value(x - eps * e)) / (2 * eps) for e in np.eye(2)])
        assert np.allclose(g, num_g, atol=1e-6)
        assert np.allclose(res.gradient(x), g)
        assert np.allclose(res.gradient(x[None])[0], g)
        num_H = np.stack([(res.gradient(x + eps * e) - res.gradient(x - eps * e)) / (2 * eps) for e in np.eye(2)], -1)
        assert np.allclose(H, num_H, atol=1e-4)
        assert np.allclose(res.hessian(x), H)
        sd = res.second_differences(x, 1e-3)
        assert np.allclose(sd, np.diag(H), atol=1e-2 * (1 + np.abs(np.diag(H)).max()))
        assert np.allclose(res.second_differences(x[None], 1e-3)[0], sd)


def test_optimizer_and_fit_run_on_the_residual_map(gm):
    f = _field([((1, -1), (1, -1))])  # the peak is covered
    f.commit()
    res = ResidualMap(gm, f)
    opt = HybridOptimizer(res, "A+HB", adaptive_local=True, oracle=(0.1, 0.01))
    opt.reset((4.0, 3.0))
    for _ in range(200):
        x, _ = opt.step()
    assert np.linalg.norm(x - [1.0, -1.0]) > 1.0  # not back on the surveyed peak
    fit = fit_quadratic(res, (1.0, -1.0), 5, 0.1)  # a hole: not a maximum
    assert not fit.shape.elliptic


def test_grid_residual_uses_grid_resolution(gm):
    grid = gm.discretize(0.2)
    res = ResidualMap(grid, _field([]))
    assert res.resolution == 0.2
    x = np.array([0.33, -0.41])
    assert np.allclose(res.second_differences(x), grid.second_differences(x))
    assert np.allclose(res.value_gradient_hessian(x)[2], grid.hessian(x))


def test_large_raster_is_lazy_and_marking_is_local():
    f = CoverageField((0, 2000, 0, 2000), 1.0)
    assert f.shape[0] > 2000 and f.cell == 1.0
    f.add_segment((1000, 1000), (1001, 1000))
    f.commit()
    assert f.evaluate([1000.5, 1000.0]) > 0.98
    assert f.raster[:100, :100].sum() == 0


def test_scalar_fast_paths_match_the_vectorized_field():
    f = _field([((0, 0), (2, 1)), ((2, 1), (2, 3))])
    f.commit()
    for p in np.random.default_rng(5).uniform(-2, 4, size=(60, 2)):
        assert f.value_at(p) == pytest.approx(float(f.evaluate(p)), abs=1e-12)
