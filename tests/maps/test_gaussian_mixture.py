"""GaussianMixture: analytic value, gradient and Hessian; validation; bounded memory."""

import tracemalloc

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from companion.maps import GaussianMixture, MapError, random_mixture


@pytest.fixture
def mixed():
    return GaussianMixture(
        [0.3, 0.5, 0.2],
        [[1.0, -2.0], [-3.0, 4.0], [0.5, 0.5]],
        [[[2.0, 0.5], [0.5, 1.0]], [[1.0, 0.0], [0.0, 4.0]], [[0.3, -0.1], [-0.1, 0.6]]],
    )


def test_value_matches_scipy_pdf(mixed):
    pts = np.random.default_rng(0).uniform(-6, 6, size=(50, 2))
    expected = sum(
        w * multivariate_normal(mu, cov).pdf(pts)
        for w, mu, cov in zip(mixed.weights, mixed.means, mixed.covariances)
    )
    np.testing.assert_allclose(mixed.value(pts), expected, rtol=1e-12)


def test_shapes_are_vectorized(mixed):
    pts = np.zeros((3, 4, 2))
    assert mixed.value(pts).shape == (3, 4)
    assert mixed.gradient(pts).shape == (3, 4, 2)
    assert mixed.hessian(pts).shape == (3, 4, 2, 2)
    assert mixed.second_differences(pts).shape == (3, 4, 2)
    assert np.ndim(mixed.value([1.0, 2.0])) == 0


def test_gradient_matches_central_differences(mixed):
    pts = np.random.default_rng(1).uniform(-5, 5, size=(40, 2))
    eps = 1e-6
    fd = np.stack(
        [(mixed.value(pts + eps * e) - mixed.value(pts - eps * e)) / (2 * eps) for e in np.eye(2)], axis=-1
    )
    np.testing.assert_allclose(mixed.gradient(pts), fd, rtol=1e-6, atol=1e-10)


def test_hessian_matches_differences_of_gradient(mixed):
    pts = np.random.default_rng(2).uniform(-5, 5, size=(40, 2))
    eps = 1e-6
    fd = np.stack(
        [(mixed.gradient(pts + eps * e) - mixed.gradient(pts - eps * e)) / (2 * eps) for e in np.eye(2)], axis=-1
    )
    np.testing.assert_allclose(mixed.hessian(pts), fd, rtol=1e-5, atol=1e-9)
    H = mixed.hessian(pts)
    np.testing.assert_allclose(H, np.swapaxes(H, -1, -2))


def test_value_gradient_hessian_agree(mixed):
    x = np.array([0.7, -1.1])
    h, g, H = mixed.value_gradient_hessian(x)
    assert h == pytest.approx(float(mixed.value(x)), rel=1e-12)
    np.testing.assert_allclose(g, mixed.gradient(x), rtol=1e-12)
    np.testing.assert_allclose(H, mixed.hessian(x), rtol=1e-12)


def test_second_differences_approach_hessian_diagonal(mixed):
    x = np.array([[0.2, 0.1], [-2.5, 3.0]])
    sd = mixed.second_differences(x, dx=1e-3)
    H = mixed.hessian(x)
    np.testing.assert_allclose(sd, np.stack([H[:, 0, 0], H[:, 1, 1]], -1), rtol=1e-4)


def test_from_std_is_diagonal_covariance():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 2.0]])
    np.testing.assert_allclose(gm.covariances[0], np.diag([1.0, 4.0]))
    assert float(gm.value([0.0, 0.0])) == pytest.approx(1.0 / (2 * np.pi * 2.0))


@pytest.mark.parametrize(
    "weights, means, covs, message",
    [
        ([1.0], [[np.nan, 0.0]], [np.eye(2)], "NaN"),
        ([np.inf], [[0.0, 0.0]], [np.eye(2)], "NaN or infinity"),
        ([-0.5], [[0.0, 0.0]], [np.eye(2)], "negative weight"),
        ([0.0, 0.0], [[0.0, 0.0], [1.0, 1.0]], [np.eye(2), np.eye(2)], "total weight is zero"),
        ([1.0], [[0.0, 0.0, 0.0]], [np.eye(2)], "means must have shape"),
        ([1.0], [[0.0, 0.0]], [np.eye(3)], "covariances must have shape"),
        ([1.0], [[0.0, 0.0]], [[[1.0, 2.0], [2.0, 1.0]]], "not positive definite"),
        ([1.0], [[0.0, 0.0]], [[[1.0, 0.2], [0.1, 1.0]]], "not symmetric"),
        ([], np.zeros((0, 2)), np.zeros((0, 2, 2)), "no components"),
    ],
)
def test_bad_mixtures_are_refused(weights, means, covs, message):
    with pytest.raises(MapError, match=message):
        GaussianMixture(weights, means, covs)


def test_bad_points_are_refused(mixed):
    with pytest.raises(ValueError, match="last axis"):
        mixed.value(np.zeros((4, 3)))


def test_large_map_over_large_grid_runs_in_bounded_memory():
    gm = random_mixture(1000, np.random.default_rng(3), bounds=(-10, 10, -10, 10))
    n = 200  # 40,000 points x 1000 components: unchunked temporaries would be > 600 MB
    tracemalloc.start()
    try:
        grid = gm.discretize(20.0 / (n - 1))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert grid.values.shape == (n, n)
    assert peak < 150e6
    # Chunking does not change the numbers.
    pts = np.random.default_rng(4).uniform(-10, 10, size=(7, 2))
    direct = sum(w * multivariate_normal(mu, c).pdf(pts) for w, mu, c in zip(gm.weights, gm.means, gm.covariances))
    np.testing.assert_allclose(gm.value(pts), direct, rtol=1e-10)


def test_random_mixture_follows_the_protocol():
    gm = random_mixture(15, np.random.default_rng(5))
    assert len(gm) == 15
    np.testing.assert_allclose(gm.weights, 1 / 15)
    assert np.all(np.abs(gm.means) <= 10)
    var = np.stack([gm.covariances[:, 0, 0], gm.covariances[:, 1, 1]])
    assert np.all((var >= 1) & (var <= 21))
    assert np.all(gm.covariances[:, 0, 1] == 0)
    stds = random_mixture(15, np.random.default_rng(5), std_range=(1, 21))
    s = np.sqrt(stds.covariances[:, 0, 0])
    assert np.all((s >= 1) & (s <= 21))
