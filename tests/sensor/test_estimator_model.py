"""Issue 15: the simulated estimator observes with the same sensor model."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.maps.sources import EstimatorConfig, SimulatedEstimator
from companion.sensor import Camera, Detection, RangeSensor

BOUNDS = (-5.0, 5.0, -5.0, 5.0)
PRIOR = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[2.0, 2.0]], bounds=BOUNDS)
CFG = EstimatorConfig(period_s=1.0, p_detect=1.0, regrow_time_s=math.inf, resolution_m=0.1)


def _value(m, n, e):
    return float(m.value(np.array([n, e])))


def test_camera_estimator_lowers_the_map_by_the_detection_probability_where_it_looked():
    cam = Camera(60, 45, 0.0, detection=Detection(p_max=0.5), altitude_m=2.0)
    est = SimulatedEstimator(PRIOR, CFG, sensor=cam)
    new = None
    for k, e in enumerate(np.linspace(-4.0, 4.0, 21)):
        new = est.observe_pose([0.0, e, -2.0], [1.0, 0.0, 0.0, 0.0], 0.3, 0.06 * k) or new
    assert new is not None
    assert _value(new, 0.0, 0.0) == pytest.approx(0.5 * _value(PRIOR, 0.0, 0.0), rel=0.02)
    assert _value(new, 3.0, 0.0) == pytest.approx(_value(PRIOR, 3.0, 0.0), rel=0.02)  # 1.15 m half-width


def test_range_sensor_estimator_sees_nothing_from_too_high_and_refuses_bad_poses():
    rs = RangeSensor(1.0, max_altitude_m=1.5, altitude_m=1.0)
    est = SimulatedEstimator(PRIOR, CFG, sensor=rs)
    outs = [est.observe_pose([0.0, e, -3.0], [0.0, 0.0, 0.0], 0.2, 0.3 * k) for k, e in enumerate(np.linspace(-2, 2, 8))]
    assert all(o is None for o in outs)  # nothing seen: nothing published
    assert est.observe_pose([0.0, 0.0, float("nan")], [0.0, 0.0, 0.0], 0.2, 3.0) is None
    assert "refused pose" in est.last_error


def test_estimator_compounds_passes_not_periods():
    """A gas sensor with p = 0.5 (r = 1 m) flown once across the centre halves the map there,
    whether a publication falls in the middle of the pass (period 0.5 s) or not (10 s); flown
    back (a second pass) it leaves 1/4. With ``looks: best`` the return adds nothing."""
    def fly(period, looks, back):
        cfg = EstimatorConfig(period_s=period, p_detect=1.0, regrow_time_s=math.inf, resolution_m=0.1)
        est = SimulatedEstimator(PRIOR, cfg, sensor=RangeSensor(1.0, 2.0, Detection(p_max=0.5), altitude_m=1.0,
                                                                looks=looks))
        es = np.linspace(-4.0, 4.0, 81)
        es = np.concatenate([es, es[::-1]]) if back else es
        for k, e in enumerate(es):
            est.observe_pose([0.0, e, -1.0], [0.0, 0.0, 0.0], 0.3, 0.05 * k)
        est.observe_pose([0.0, es[-1], -1.0], [0.0, 0.0, 0.0], 0.3, 100.0)  # publish what is left
        return _value(est.current, 0.0, 0.0) / _value(PRIOR, 0.0, 0.0)

    assert fly(0.5, "passes", False) == pytest.approx(0.5, abs=0.01)
    assert fly(10.0, "passes", False) == pytest.approx(0.5, abs=0.01)
    assert fly(0.5, "passes", True) == pytest.approx(0.25, abs=0.01)
    assert fly(10.0, "passes", True) == pytest.approx(0.25, abs=0.01)
    assert fly(10.0, "best", True) == pytest.approx(0.5, abs=0.01)
