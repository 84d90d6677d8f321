"""The vehicle's limits (issue 19) cap the follower's settings, and say which."""

from __future__ import annotations

import math

import pytest

from companion.config import FollowerConfig
from companion.follower.limits import G, VehicleLimits, limit_follower


def test_settings_above_the_vehicle_are_capped_with_a_note():
    cfg = FollowerConfig(v_des=8.0, max_lateral_acceleration=4.0, start_acceleration=3.5, max_tilt_deg=40.0)
    out, notes = limit_follower(cfg, VehicleLimits(xy_speed_max=6.0, horizontal_acceleration=3.0, tilt_max_deg=30.0))
    assert out.v_des == 6.0
    assert out.max_lateral_acceleration == 3.0  # min(MPC_ACC_HOR, g tan 30 = 5.66)
    assert out.start_acceleration == 3.0
    assert out.max_tilt_deg == 30.0
    assert out.braking_deceleration == cfg.braking_deceleration  # 1.0 already below
    assert len(notes) == 4 and any("v_des 8 is above" in n for n in notes)


def test_tilt_bounds_the_lateral_acceleration_and_the_command():
    cfg = FollowerConfig(max_lateral_acceleration=5.0, max_acceleration=8.0)
    out, _ = limit_follower(cfg, VehicleLimits(horizontal_acceleration=6.0, tilt_max_deg=20.0))
    assert out.max_lateral_acceleration == pytest.approx(G * math.tan(math.radians(20.0)))
    assert out.max_acceleration == pytest.approx(G * math.tan(math.radians(20.0)))


def test_nothing_known_or_nothing_above_leaves_the_config():
    cfg = FollowerConfig()
    assert limit_follower(cfg, VehicleLimits()) == (cfg, [])
    assert limit_follower(cfg, VehicleLimits(xy_speed_max=12.0, horizontal_acceleration=3.0))[0] == cfg


def test_a_limit_switched_off_stays_off():
    cfg = FollowerConfig.thesis_law()
    out, _ = limit_follower(cfg, VehicleLimits(horizontal_acceleration=3.0))
    assert out.max_lateral_acceleration == 0.0 and out.start_acceleration == 0.0


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_implausible_limits_are_refused(bad):
    with pytest.raises(ValueError, match="xy_speed_max"):
        VehicleLimits(xy_speed_max=bad)


def test_the_vertical_limits_cap_the_closing_speed():
    cfg = FollowerConfig(approach_speed=2.0)
    out, notes = limit_follower(cfg, VehicleLimits(xy_speed_max=1.8, up_speed_max=3.0, down_speed_max=1.2))
    assert out.approach_speed == 1.2  # the lowest of 1.8 (horizontal) and 1.2 (down)
    assert len(notes) == 2
