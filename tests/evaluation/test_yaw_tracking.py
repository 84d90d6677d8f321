"""Issue 15: report.json's yaw tracking, the vehicle's yaw against the planned yaw."""

import math

import numpy as np
import pytest

from companion.evaluation.report import yaw_tracking
from companion.follower.yaw import YawPlanner


def _ticks(n=500, dt=0.02, lag_deg=2.0, lead=(0.0, 0.0)):
    yp = YawPlanner("hold", 30.0, hold_yaw_deg=120.0, lead_s=lead[0], lead_accel_s2=lead[1], max_accel_deg_s2=40.0)
    t = np.arange(n) * dt
    sp, plan = [], []
    for k in range(n):
        sp.append(yp.update(dt if k else 0.0))
        plan.append(yp.yaw)
    yaw = np.array(plan) - math.radians(lag_deg)  # the vehicle trails the plan by lag_deg
    q = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], 1)
    rpy = np.stack([0 * t, 0 * t, np.array(sp)], 1)
    return {"t": t, "rpy": rpy, "q": q, "surveying": np.ones(n), "streaming": np.ones(n)}


@pytest.mark.parametrize("lead", [(0.0, 0.0), (0.4, 0.08)])
def test_yaw_tracking_measures_against_the_plan_behind_the_setpoints(lead):
    r = yaw_tracking(_ticks(lead=lead), *lead)
    assert r["rms_deg"] == pytest.approx(2.0, abs=1e-6) and r["max_deg"] == pytest.approx(2.0, abs=1e-6)
    assert r["setpoint_span_deg"] == pytest.approx(120.0, abs=0.5)  # (the braked plan overshoots < 0.5 deg)
    if lead[0] > 0:  # the setpoints sent lead the plan: against them the error is larger
        assert r["vs_setpoint_rms_deg"] > r["rms_deg"] + 1.0


def test_yaw_tracking_skips_ticks_without_a_measured_attitude_and_short_logs():
    ticks = _ticks()
    ticks["q"][:100] = 0.0  # never measured
    r = yaw_tracking(ticks)
    assert np.isfinite(r["rms_deg"]) and r["max_deg"] == pytest.approx(2.0, abs=1e-6)
    ticks["surveying"][:] = 0.0
    assert yaw_tracking(ticks) is None
