"""DragEstimator and the follower against a draggy vehicle (our addition to the thesis)."""

import math

import numpy as np
import pytest

from companion.config import FollowerConfig
from testkit.closed_loop import fly, thesis_test1_waypoints
from companion.follower.drag import DragEstimator
from testkit.point_mass import LaggedPointMass


def test_estimator_learns_k_from_velocity_and_residual():
    rng = np.random.default_rng(0)
    est = DragEstimator()
    k_true = 0.8
    for i in range(100):  # 10 s at 10 Hz, the velocity turning on a circle
        v = 0.7 * np.array([math.cos(0.07 * i), math.sin(0.07 * i)])
        est.update(0.1, v, -k_true * v + rng.normal(0, 0.2, 2))
    assert est.k == pytest.approx(k_true, abs=0.08)


def test_estimator_is_bounded_and_refuses_nan():
    est = DragEstimator(k_max=2.0)
    for _ in range(50):
        est.update(0.1, (1.0, 0.0), (-100.0, 0.0))
    assert est.k <= 2.0
    for _ in range(50):
        est.update(0.1, (1.0, 0.0), (100.0, 0.0))
    assert est.k >= 0.0
    with pytest.raises(ValueError):
        est.update(0.1, (math.nan, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError):
        DragEstimator(initial=-1.0)


def test_follower_flies_a_draggy_vehicle():
    """PX4 SIH's drag (1 N/(m/s) on 1 kg) with noisy velocity: the estimate is fed forward."""
    start, wps = thesis_test1_waypoints(laps=2)
    veh = LaggedPointMass(position=start, drag=1.0)
    ours = fly(start, wps, FollowerConfig(v_des=0.7), vehicle=veh, velocity_noise_mps=0.01,
               position_noise_m=0.003, seed=1)
    veh = LaggedPointMass(position=start, drag=1.0)
    blind = fly(start, wps, FollowerConfig(v_des=0.7, drag_estimator=False), vehicle=veh,
                velocity_noise_mps=0.01, position_noise_m=0.003, seed=1)
    assert ours.rmse <= 0.05
    assert blind.rmse > 2 * ours.rmse  # without the estimate the vehicle lags on the circle


def test_a_steady_wind_is_a_bias_not_a_drag_that_swings_with_the_heading():
    """In wind W the residual is -k (v - W): the bias k W has its own states. The one-state
    fit (``bias_std=0``, the estimator before ``companion bench world``) reads it as a drag
    swinging with the heading."""
    wind, k_true = np.array([1.2, 0.0]), 0.8
    ks = {}
    for bias_std in (0.0, 0.05):
        rng = np.random.default_rng(0)
        est = DragEstimator(bias_std=bias_std)
        seen = []
        for i in range(300):  # 30 s at 10 Hz on a circle at 0.7 m/s
            v = 0.7 * np.array([math.cos(0.07 * i), math.sin(0.07 * i)])
            est.update(0.1, v, -k_true * (v - wind) + rng.normal(0, 0.2, 2))
            seen.append(est.k)
        ks[bias_std] = (min(seen[-100:]), max(seen[-100:]), est.bias)
    lo, hi, _ = ks[0.0]
    assert hi - lo > 0.5  # the old fit swings by more than half the true drag
    lo, hi, bias = ks[0.05]
    assert k_true - 0.1 <= lo <= hi <= k_true + 0.1
    assert bias == pytest.approx(k_true * wind, abs=0.15)


def test_follower_flies_a_draggy_vehicle_in_wind():
    """1.2 m/s of steady wind on SIH's drag: the bias is fed forward, the tracking holds."""
    start, wps = thesis_test1_waypoints(laps=2)
    veh = LaggedPointMass(position=start, drag=1.0, wind_ned=(1.2, -0.5, 0.0))
    ours = fly(start, wps, FollowerConfig(v_des=0.7), vehicle=veh, velocity_noise_mps=0.01,
               position_noise_m=0.003, seed=1)
    assert ours.rmse <= 0.05
