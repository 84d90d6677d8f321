"""The connect phase reads the vehicle's limits (issue 19): answered ones cap the follower,
missing or implausible ones leave the config's value and say so."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

from companion.config import CompanionConfig, FollowerConfig
from companion.mavlink_io.autopilots import flavour_named
from companion.mavlink_io.errors import CommandError
from companion.mission.connect_reads import read_limits


def _mission(params: dict, follower: FollowerConfig):
    async def read_param(name, timeout_s=None):
        if name not in params:
            raise CommandError(0, f"PARAM_REQUEST_READ {name}", None, detail="no PARAM_VALUE answer")
        return params[name]

    events = []
    m = SimpleNamespace(vehicle=SimpleNamespace(flavour=flavour_named("px4"), read_param=read_param),
                        config=CompanionConfig(follower=follower), outcome=SimpleNamespace(vehicle_limits=None),
                        event=lambda kind, text: events.append(text))
    return m, events


def test_limits_read_cap_the_follower_and_reach_the_outcome():
    m, events = _mission({"MPC_XY_VEL_MAX": 5.0, "MPC_ACC_HOR": 2.0, "MPC_TILTMAX_AIR": 30.0,
                          "MPC_Z_VEL_MAX_UP": 3.0, "MPC_Z_VEL_MAX_DN": 1.5},
                         FollowerConfig(v_des=8.0, max_lateral_acceleration=3.0))
    limits = asyncio.run(read_limits(m))
    assert limits.xy_speed_max == 5.0 and limits.tilt_max_deg == 30.0
    assert m.config.follower.v_des == 5.0 and m.config.follower.max_lateral_acceleration == 2.0
    rec = m.outcome.vehicle_limits
    assert rec["params"]["MPC_ACC_HOR"] == 2.0 and rec["follower"]["v_des"] == 5.0
    assert any("v_des 8 is above" in e for e in events) and rec["capped"]


def test_missing_and_implausible_limits_leave_the_config():
    follower = FollowerConfig(v_des=8.0)
    m, events = _mission({"MPC_XY_VEL_MAX": float("nan"), "MPC_TILTMAX_AIR": 120.0}, follower)
    limits = asyncio.run(read_limits(m))
    assert limits.xy_speed_max is None and limits.tilt_max_deg is None
    assert m.config.follower == follower
    assert any("MPC_ACC_HOR not read" in e for e in events)
    assert any("MPC_XY_VEL_MAX = nan is not a plausible limit" in e for e in events)
    assert m.outcome.vehicle_limits["params"] == {}
