"""Issue 15: the yaw planner in the follower (rate and acceleration limits, the setpoint's lead
and its inverse, the config's builder)."""

import math

import numpy as np
import pytest

from companion.config import CompanionConfig, FollowerConfig
from companion.follower import Follower
from companion.follower.yaw import YawPlanner, plan_from_setpoints, yaw_planner
from companion.sensor.settings import SensorConfig


def _fly_east(follower, ticks=400, dt=0.02):
    """Tick a follower whose vehicle sits on the virtual target of a path heading east."""
    for e in range(1, 30):
        follower.append_waypoint((0.0, float(e), -1.0))
    out, p = [], (0.0, 0.0, -1.0)
    for k in range(ticks):
        cmd = follower.tick(dt if k else 0.0, p, cmd.target_velocity if k else (0.0, 0.0, 0.0))
        p = cmd.target_position
        out.append(cmd)
    return out


def test_the_follower_flies_the_planned_yaw_within_its_rate_limit():
    plain = _fly_east(Follower(FollowerConfig(yaw_deg=10.0)), ticks=50)
    assert all(c.yaw == pytest.approx(math.radians(10.0)) for c in plain)  # the constant, as before
    cmds = _fly_east(Follower(FollowerConfig(), yaw_planner=YawPlanner("path", max_rate_deg_s=30.0)))
    yaw = np.unwrap([c.yaw for c in cmds])
    assert np.max(np.abs(np.diff(yaw))) <= math.radians(30.0) * 0.02 + 1e-9
    assert yaw[-1] == pytest.approx(math.pi / 2, abs=1e-6)  # the nose along the path (east)
    # 90 deg at 30 deg/s: not there before 3 s (150 ticks), there soon after
    assert yaw[140] < math.pi / 2 - 0.01 and yaw[200] == pytest.approx(math.pi / 2, abs=1e-6)


def test_acceleration_limit_ramps_the_rate_and_stops_on_the_target():
    yp = YawPlanner("hold", max_rate_deg_s=40.0, hold_yaw_deg=90.0, max_accel_deg_s2=20.0)
    dt, yaws = 0.01, []
    for _ in range(800):
        yp.update(dt)
        yaws.append(yp.yaw)
    rate = np.diff(yaws) / dt
    assert np.max(np.abs(np.diff(rate))) / dt <= math.radians(20.0) * 1.001  # acceleration bounded
    assert np.max(rate) <= math.radians(40.0) + 1e-9
    # the fastest 90 deg turn at 20 deg/s^2 (peaking at 30 deg/s < 40): 2 sqrt(90 / 20) = 4.24 s
    assert yaws[370] < math.radians(89.0) and yaws[-1] == pytest.approx(math.pi / 2, abs=1e-4)
    assert max(yaws) <= math.pi / 2 + math.radians(0.5)  # braked: no overshoot worth the name


def test_the_lead_is_undone_exactly_from_the_setpoints_sent():
    yp = YawPlanner("path", 30.0, lead_s=0.4, lead_accel_s2=0.08, max_accel_deg_s2=30.0)
    t, ts, sent, plan = 0.0, [], [], []
    for k in range(1500):
        dt = 0.02 if k else 0.0
        t += dt
        a = 3.0 * math.sin(0.3 * t)
        sent.append(yp.update(dt, (math.cos(a), math.sin(a))))
        ts.append(t)
        plan.append(yp.yaw)
    sent_u, plan_u = np.unwrap(sent), np.unwrap(plan)
    rate = np.gradient(plan_u, ts)
    # the setpoint leads the plan where it turns, by about lead_s times the rate
    k = int(np.argmax(np.abs(rate)))
    assert sent_u[k] - plan_u[k] == pytest.approx(0.4 * rate[k], abs=0.02)
    rec = plan_from_setpoints(sent, ts, 0.4, 0.08)
    assert np.max(np.abs(np.angle(np.exp(1j * (rec - plan_u))))) < 1e-9
    assert np.array_equal(plan_from_setpoints(sent, ts, 0.0), np.unwrap(sent))  # no lead: the setpoints


def test_yaw_planner_from_the_config():
    cfg = CompanionConfig()
    assert yaw_planner(cfg, (1.0, 0.0, 0.0, 0.0)) is None  # fixed: the constant follower.yaw_deg
    s = SensorConfig(yaw_mode="hold", yaw_rate_deg_s=20.0, yaw_lead_s=0.3, yaw_accel_deg_s2=50.0)
    cfg = CompanionConfig(sensor=s, follower=FollowerConfig(yaw_deg=45.0))
    q = (math.cos(math.radians(60) / 2), 0.0, 0.0, math.sin(math.radians(60) / 2))  # yawed 60 deg
    yp = yaw_planner(cfg, q)
    assert yp.mode == "hold" and yp.yaw == pytest.approx(math.radians(60.0))
    assert yp.max_rate == pytest.approx(math.radians(20.0)) and yp.lead_s == 0.3
    assert yp.hold_yaw == pytest.approx(math.radians(45.0)) and yp.max_accel == pytest.approx(math.radians(50.0))


@pytest.mark.parametrize("kw", [{"lead_s": -0.1}, {"lead_accel_s2": math.nan}, {"max_accel_deg_s2": 0.0}])
def test_bad_lead_and_acceleration_are_refused(kw):
    with pytest.raises(ValueError):
        YawPlanner("path", **kw)


def test_peak_mode_turns_the_nose_to_the_peak_the_follower_is_given():
    f = Follower(FollowerConfig(), yaw_planner=YawPlanner("peak", max_rate_deg_s=90.0))
    f.yaw_peak = (-5.0, -5.0)  # south-west of the path's start
    cmds = _fly_east(f, ticks=200)
    # the bearing from the vehicle to the peak: -135 deg at the start, turning as it flies east
    p = cmds[-1].target_position
    bearing = math.atan2(-5.0 - p[1], -5.0 - p[0])
    assert cmds[-1].yaw == pytest.approx(bearing, abs=math.radians(2.0))
