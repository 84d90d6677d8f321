"""The log's raster of a mixture (``map_raster``): one matrix product for axis-aligned
Gaussians, the same grid and values as ``discretize`` (eq. 2.26) on random mixtures."""

from __future__ import annotations

import numpy as np
import pytest

from companion.logs.flightlog import map_raster, mixture_raster
from companion.maps.mixture import GaussianMixture, random_mixture


@pytest.mark.parametrize("seed,n,bounds", [(0, 1, (-5.0, 5.0, -5.0, 5.0)), (1, 37, (-15.0, 15.0, -9.0, 4.0)),
                                           (2, 300, (0.0, 3.0, -40.0, 40.0))])
def test_separable_raster_equals_discretize(seed, n, bounds):
    rng = np.random.default_rng(seed)
    m = random_mixture(n, rng, bounds=bounds)
    res = max(bounds[1] - bounds[0], bounds[3] - bounds[2]) / 400.0
    fast, ref = mixture_raster(m, res), m.discretize(res)
    assert fast.values.shape == ref.values.shape and fast.bounds == ref.bounds
    np.testing.assert_allclose(fast.values, ref.values, rtol=1e-12, atol=1e-15 * ref.values.max())
    assert fast.source is m
    np.testing.assert_allclose(map_raster(m).values, ref.values, rtol=1e-12, atol=1e-15 * ref.values.max())


def test_a_tilted_gaussian_is_discretized():
    m = GaussianMixture([1.0], [[0.0, 0.0]], [[[2.0, 0.7], [0.7, 1.0]]], bounds=(-4.0, 4.0, -4.0, 4.0))
    np.testing.assert_array_equal(map_raster(m).values, m.discretize(8.0 / 400.0).values)
