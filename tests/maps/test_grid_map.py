"""GridMap: bilinear interpolation, pseudo-gradient, second differences, locality."""

import numpy as np
import pytest

from companion.maps import GaussianMixture, GridMap, MapError


def bilinear_grid(n0=12, n1=9, res=0.5, origin=(-2.0, 1.0)):
    north = origin[0] + res * np.arange(n0)
    east = origin[1] + res * np.arange(n1)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    f = lambda x, y: 20.0 + 0.3 * x - 0.7 * y + 0.25 * x * y  # noqa: E731
    return GridMap(f(nn, ee), origin, res), f


def test_bilinear_interpolation_is_exact_on_a_bilinear_function():
    grid, f = bilinear_grid()
    b = grid.bounds
    rng = np.random.default_rng(0)
    pts = np.stack([rng.uniform(b[0], b[1], 200), rng.uniform(b[2], b[3], 200)], -1)
    np.testing.assert_allclose(grid.value(pts), f(pts[:, 0], pts[:, 1]), rtol=1e-12)


def test_interpolation_hits_node_values():
    v = np.random.default_rng(1).uniform(0, 1, size=(6, 7))
    grid = GridMap(v, (10.0, -3.0), 0.25)
    nn, ee = np.meshgrid(10.0 + 0.25 * np.arange(6), -3.0 + 0.25 * np.arange(7), indexing="ij")
    np.testing.assert_allclose(grid.value(np.stack([nn, ee], -1)), v, rtol=1e-12)


def test_pseudo_gradient_is_eq_2_28_at_interior_nodes():
    v = np.random.default_rng(2).uniform(0, 1, size=(8, 8))
    grid = GridMap(v, (0.0, 0.0), 0.5)
    i, j = 3, 4
    expected = [(v[i + 1, j] - v[i - 1, j]) / 1.0, (v[i, j + 1] - v[i, j - 1]) / 1.0]
    np.testing.assert_allclose(grid.gradient([i * 0.5, j * 0.5]), expected, rtol=1e-12)


def test_gradient_of_a_linear_map_is_exact_inside():
    grid, _ = bilinear_grid()
    # interior away from the edge rows (edges use repeated cells)
    x = np.array([0.6, 2.3])
    slope = np.array([0.3 + 0.25 * x[1], -0.7 + 0.25 * x[0]])
    # The pseudo-gradient of a bilinear function is the bilinear blend of node slopes: exact.
    np.testing.assert_allclose(grid.gradient(x), slope, rtol=1e-9)


def test_discretized_mixture_tracks_the_mixture():
    gm = GaussianMixture.from_std([0.6, 0.4], [[0.0, 0.0], [3.0, -2.0]], [[1.0, 2.0], [1.5, 1.0]])
    grid = gm.discretize(0.05, (-6, 6, -6, 6))
    assert grid.source is gm
    pts = np.random.default_rng(3).uniform(-4, 4, size=(100, 2))
    np.testing.assert_allclose(grid.value(pts), gm.value(pts), atol=2e-4)
    np.testing.assert_allclose(grid.gradient(pts), gm.gradient(pts), atol=2e-3)
    sd_true = gm.second_differences(pts, 0.05)
    np.testing.assert_allclose(grid.second_differences(pts), sd_true, atol=5e-3)
    H = gm.hessian(pts)
    np.testing.assert_allclose(grid.hessian(pts), H, atol=5e-3)


def test_queries_read_only_local_cells():
    """A value far from the query point must not change the answer (local 4x4 patch)."""
    v = np.ones((50, 50))
    grid_a = GridMap(v, (0.0, 0.0), 1.0)
    v2 = v.copy()
    v2[40:, 40:] = 100.0
    grid_b = GridMap(v2, (0.0, 0.0), 1.0)
    x = np.array([10.3, 12.7])
    for name in ("value", "gradient", "second_differences", "hessian"):
        np.testing.assert_array_equal(getattr(grid_a, name)(x), getattr(grid_b, name)(x))


def test_points_outside_are_clamped_to_the_edge():
    grid, _ = bilinear_grid()
    b = grid.bounds
    assert grid.value([b[0] - 5.0, b[2]]) == pytest.approx(float(grid.value([b[0], b[2]])))


@pytest.mark.parametrize(
    "values, message",
    [
        (np.full((5, 5), np.nan), "NaN"),
        (np.where(np.eye(5) > 0, -1.0, 1.0), "negative value"),
        (np.zeros((5, 5)), "total mass is zero"),
        (np.ones(25), "2-D"),
        (np.ones((2, 9)), "at least 4x4"),
    ],
)
def test_bad_grids_are_refused(values, message):
    with pytest.raises(MapError, match=message):
        GridMap(values, (0.0, 0.0), 1.0)


def test_bad_resolution_or_origin():
    with pytest.raises(MapError, match="resolution"):
        GridMap(np.ones((5, 5)), (0.0, 0.0), 0.0)
    with pytest.raises(MapError, match="origin"):
        GridMap(np.ones((5, 5)), (0.0, np.inf), 1.0)
