"""Bilinear sampling between pixel centres and block averaging (pure numerics)."""

from __future__ import annotations

import numpy as np

from companion.geo.resample import bilinear_at_pixels, block_average


def test_pixel_centres_give_the_pixels_and_midpoints_the_mean():
    v = np.arange(12.0).reshape(3, 4)
    rows, cols = np.mgrid[0:3, 0:4]
    out, inside = bilinear_at_pixels(v, cols + 0.5, rows + 0.5)
    np.testing.assert_array_equal(out, v)
    assert inside.all()
    mid, _ = bilinear_at_pixels(v, np.array([1.0]), np.array([1.5]))  # between (1, 0) and (1, 1)
    assert mid[0] == (v[1, 0] + v[1, 1]) / 2


def test_a_linear_field_is_reproduced_and_outside_is_zero():
    rows, cols = np.mgrid[0:5, 0:6]
    v = 2.0 * (cols + 0.5) - 3.0 * (rows + 0.5) + 20.0  # linear in pixel coordinates
    c, r = np.array([0.7, 3.3, 5.4, -0.2, 7.0]), np.array([0.9, 2.2, 4.1, 1.0, 1.0])
    out, inside = bilinear_at_pixels(v, c, r)
    np.testing.assert_allclose(out[:3], 2.0 * c[:3] - 3.0 * r[:3] + 20.0)
    assert list(inside) == [True, True, True, False, False] and out[3] == 0.0 and out[4] == 0.0


def test_block_average_keeps_the_mean_of_each_block():
    v = np.arange(36.0).reshape(6, 6)
    out = block_average(v, 3)
    assert out.shape == (2, 2)
    assert out[0, 0] == v[:3, :3].mean() and out[1, 1] == v[3:, 3:].mean()
    assert block_average(np.ones((5, 5)), 2).shape == (3, 3)  # partial blocks average what they have
