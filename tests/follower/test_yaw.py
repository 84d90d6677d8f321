"""Issue 15: yaw planning within the yaw-rate limit, across +-pi."""

import math

import numpy as np
import pytest

from companion.follower.yaw import YawPlanner, wrap_angle


def test_path_mode_turns_at_most_the_rate_limit_then_tracks_the_tangent():
    y = YawPlanner("path", max_rate_deg_s=30.0)
    dt = 0.1
    out = [y.update(dt, (0.0, 1.0)) for _ in range(40)]  # heading east: +90 deg
    steps = np.degrees(np.abs(np.diff([0.0] + out)))
    assert np.all(steps <= 3.0 + 1e-9)  # 30 deg/s * 0.1 s
    assert out[9] == pytest.approx(math.radians(30.0))  # 1 s at the limit
    assert out[29] == pytest.approx(math.pi / 2) and out[-1] == pytest.approx(math.pi / 2)


def test_crossing_plus_minus_pi_takes_the_short_way_without_a_jump():
    y = YawPlanner("path", max_rate_deg_s=90.0, initial_yaw_rad=math.radians(170.0))
    target = (math.cos(math.radians(-170.0)), math.sin(math.radians(-170.0)))  # 20 deg away across pi
    seq = [y.update(0.05, target) for _ in range(10)]
    unwrapped = np.unwrap([math.radians(170.0)] + seq)
    assert np.all(np.diff(unwrapped) >= 0)  # always the short way (through +180), never back
    assert unwrapped[5] == pytest.approx(math.radians(190.0))  # 4.5 deg a step: there after 5 steps
    assert np.max(np.abs(np.diff(unwrapped))) <= math.radians(4.5) + 1e-9
    assert seq[-1] == pytest.approx(math.radians(-170.0))
    assert all(-math.pi < s <= math.pi for s in seq)


def test_hold_mode_ignores_the_path_and_peak_points_at_the_peak():
    h = YawPlanner("hold", max_rate_deg_s=1000.0, hold_yaw_deg=-45.0)
    assert h.update(1.0, (1.0, 0.0), (0, 0), (5, 5)) == pytest.approx(math.radians(-45.0))
    p = YawPlanner("peak", max_rate_deg_s=1000.0)
    assert p.update(1.0, (1.0, 0.0), (1.0, 1.0), (1.0, -4.0)) == pytest.approx(-math.pi / 2)  # due west
    # right above the peak the bearing is meaningless: keep the last target
    assert p.update(1.0, (1.0, 0.0), (1.0, -3.9), (1.0, -4.0)) == pytest.approx(-math.pi / 2)


def test_degenerate_inputs_keep_the_last_target_and_dt_zero_holds():
    y = YawPlanner("path", max_rate_deg_s=10.0)
    a = y.update(0.5, (1.0, 1.0))
    assert y.update(0.0, (0.0, 1.0)) == a  # no time, no turn
    b = y.update(0.5, (0.0, 0.0))  # no tangent: keeps heading for north-east
    assert b == pytest.approx(a + math.radians(5.0))
    assert y.update(0.5, (float("nan"), 1.0)) == pytest.approx(b + math.radians(5.0))


@pytest.mark.parametrize("kw", [{"mode": "spin"}, {"max_rate_deg_s": 0.0}, {"max_rate_deg_s": float("nan")},
                                {"hold_yaw_deg": float("inf")}])
def test_bad_yaw_settings_are_refused(kw):
    with pytest.raises(ValueError):
        YawPlanner(**kw)
    with pytest.raises(ValueError):
        YawPlanner().update(-0.1, (1.0, 0.0))


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
