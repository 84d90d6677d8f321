"""The hover-thrust filter given a velocity difference over a denormal dt (found by the guard's
property test: the control loop stopped on ``ValueError``): no correction, the estimate holds."""

from __future__ import annotations

import math

import pytest

from companion.follower.attitude import HoverThrustEstimator


def test_infinite_noise_scale_is_no_information():
    est = HoverThrustEstimator(0.49)
    before = est.hover_thrust
    for accel in (-math.inf, math.inf, 3.0):
        assert est.update(5e-324, 0.49, accel, noise_scale=math.inf) == before
    assert est.update(0.02, 0.49, -2.0) != before   # a real measurement still moves it


def test_nan_is_still_refused():
    est = HoverThrustEstimator(0.49)
    with pytest.raises(ValueError, match="not finite"):
        est.update(0.02, 0.49, math.nan)
    with pytest.raises(ValueError, match="not finite"):
        est.update(0.02, 0.49, 1.0, noise_scale=math.nan)
    with pytest.raises(ValueError, match="not finite"):
        est.update(0.02, 0.49, math.inf)    # an infinite acceleration with a finite noise
