"""Issue 11 (follower part): reset keeps the estimate, a 5x hover error, the hand-over API."""

import math

import numpy as np
import pytest

from companion.config import FollowerConfig
from companion.follower import Follower, HoverThrustEstimator
from companion.follower.handover import HandoverBlend
from testkit.point_mass import LaggedPointMass

DT = 0.02
LEVEL = (1.0, 0.0, 0.0, 0.0)


def hover_flight(fol, veh, seconds, on_tick=None):
    """Fly ``seconds`` holding the follower's path; returns per-tick (z, hover estimate, cmd)."""
    zs, hs, cmds = [], [], []
    for k in range(int(round(seconds / DT))):
        cmd = fol.tick(0.0 if k == 0 else DT, veh.position.tolist(), veh.velocity.tolist())
        veh.command(cmd.quaternion, cmd.thrust)
        veh.step(DT)
        zs.append(float(veh.position[2]))
        hs.append(cmd.hover_thrust)
        cmds.append(cmd)
    return np.array(zs), np.array(hs), cmds


def test_reset_seeds_the_inner_loop_model_from_the_current_estimate():
    """Issue 11 bug: reset() put the configured 0.49 in the model's thrust channel; the
    estimate jumped and a vehicle with true hover 0.12 climbed about 0.2 m at survey start."""
    veh = LaggedPointMass(position=(0.0, 0.0, -1.0), hover_thrust=0.12)
    fol = Follower(FollowerConfig(), hover_thrust=0.49)
    fol.append_waypoint((0.0, 0.0, -1.0))
    zs, hs, _ = hover_flight(fol, veh, 20.0)  # learn the hover thrust, settle
    assert abs(hs[-1] - 0.12) < 0.002 and abs(zs[-1] + 1.0) < 0.01
    fol.reset(clear_path=True)  # the survey starts where the vehicle is
    fol.append_waypoint(veh.position.tolist())
    z0 = float(veh.position[2])
    zs, hs, _ = hover_flight(fol, veh, 5.0)
    assert np.abs(zs - z0).max() < 0.01  # today's code: about 0.2 m
    assert np.abs(hs - 0.12).max() < 0.002


@pytest.mark.parametrize("true, assumed", [(0.10, 0.49), (0.75, 0.15)])
def test_hover_estimator_converges_from_a_5x_error_within_2_s(true, assumed):
    veh = LaggedPointMass(position=(0.0, 0.0, -1.0), hover_thrust=true)
    fol = Follower(FollowerConfig(), hover_thrust=assumed)
    fol.append_waypoint((0.0, 0.0, -1.0))
    zs, hs, _ = hover_flight(fol, veh, 15.0)
    assert abs(hs[0] - assumed) < 1e-12
    assert np.all(np.abs(hs[int(2.0 / DT):] - true) < 0.05 * true)  # within 5 % from 2 s on
    assert abs(zs[-1] + 1.0) < 0.02  # and back on the altitude


def test_hover_estimator_clamps_cover_0_05_to_0_95():
    for true in (0.06, 0.93):
        est = HoverThrustEstimator(0.49)
        for _ in range(200):  # level, thrust 0.49: a_z = g (1 - 0.49 / true)
            est.update(DT, 0.49, 9.80665 * (1.0 - 0.49 / true))
        assert est.hover_thrust == pytest.approx(true, rel=0.01)
    est = HoverThrustEstimator(0.49)
    for _ in range(200):
        est.update(DT, 0.49, -1e3)
    assert est.hover_thrust == pytest.approx(0.05)
    with pytest.raises(ValueError):
        HoverThrustEstimator(0.5, h_min=0.0)


def test_a_single_outlier_moves_the_estimate_a_bounded_step():
    est = HoverThrustEstimator(0.49)
    for _ in range(50):
        est.update(DT, 0.49, 0.0)
    est.update(DT, 0.49, -200.0)
    assert abs(est.hover_thrust - 0.49) < 0.05
    for _ in range(50):
        est.update(DT, 0.49, 0.0)
    assert abs(est.hover_thrust - 0.49) < 0.005


def test_handover_continues_the_autopilot_command_then_blends():
    veh = LaggedPointMass(position=(0.0, 0.0, -1.0), hover_thrust=0.49)
    fol = Follower(FollowerConfig(), hover_thrust=0.49)
    fol.append_waypoint((0.0, 0.0, -1.0))
    fol.append_waypoint((3.0, 0.0, -1.0))
    fol.append_waypoint((6.0, 0.0, -1.0))
    q_ap = (math.cos(0.05), math.sin(0.05), 0.0, 0.0)  # the autopilot rolls 0.1 rad
    fol.begin_handover(0.5, q_ap, blend_s=1.0)
    cmds = hover_flight(fol, veh, 2.0)[2]
    assert cmds[0].thrust == pytest.approx(0.5) and cmds[0].quaternion == pytest.approx(q_ap)
    thrusts = np.array([c.thrust for c in cmds])
    assert np.abs(np.diff(thrusts[:50])).max() < 0.02  # no jump while blending
    # After blend_s the command is the follower's own (thrust from the estimate and u_des).
    last = cmds[-1]
    hover = last.hover_thrust
    expected = hover * math.sqrt(sum(u * u for u in (last.u_des[0], last.u_des[1],
                                                      last.u_des[2] - 9.80665))) / 9.80665
    assert last.thrust == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("blend_s", [0.0, 0.5])
def test_handover_blend_weights(blend_s):
    hb = HandoverBlend(0.3, LEVEL, blend_s)
    q1 = (math.cos(0.2), 0.0, math.sin(0.2), 0.0)
    q, t = hb.apply(0.02, q1, 0.6)
    if blend_s == 0.0:
        assert t == 0.6 and q == q1 and hb.done
        return
    assert t == 0.3 and q == pytest.approx(LEVEL)
    for _ in range(12):
        q, t = hb.apply(0.02, q1, 0.6)
    assert t == pytest.approx(0.3 + 0.3 * 0.24 / 0.5)
    for _ in range(20):
        q, t = hb.apply(0.02, q1, 0.6)
    assert hb.done and t == 0.6 and q == q1
    with pytest.raises(ValueError, match="handover thrust"):
        HandoverBlend(math.nan, LEVEL)
    with pytest.raises(ValueError, match="quaternion"):
        HandoverBlend(0.3, (0.0, 0.0, 0.0, 0.0))


def test_handover_on_a_light_vehicle_does_not_climb():
    """True hover 0.10, config 0.49: begin_handover(0.10, level), then fly a path."""
    veh = LaggedPointMass(position=(0.0, 0.0, -1.0), hover_thrust=0.10)
    fol = Follower(FollowerConfig(), hover_thrust=0.49)
    fol.reset(clear_path=True, reset_hover=False)
    for p in [(0.0, 0.0, -1.0), (1.0, 0.0, -1.0), (2.0, 1.0, -1.0), (3.0, 0.0, -1.0),
              (4.0, 0.0, -1.0)]:
        fol.append_waypoint(p)
    fol.begin_handover(0.10, LEVEL, blend_s=1.0)
    zs, hs, _ = hover_flight(fol, veh, 12.0)
    assert np.abs(zs + 1.0).max() <= 0.3
    assert abs(hs[0] - 0.10) < 1e-9 and np.abs(hs - 0.10).max() < 0.01


def test_seed_hover_thrust_and_reset_keep_it():
    fol = Follower(FollowerConfig(), hover_thrust=0.49)
    fol.seed_hover_thrust(0.2)
    assert fol.hover_thrust == pytest.approx(0.2)
    fol.reset(clear_path=True)
    assert fol.hover_thrust == pytest.approx(0.2)
    fol.reset(clear_path=True, reset_hover=True)  # back to the seed, not the configured 0.49
    assert fol.hover_thrust == pytest.approx(0.2)
    cmd = fol.tick(0.0, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0))
    assert cmd.thrust == pytest.approx(0.2, abs=1e-9)
    for bad in (math.nan, 0.0, 1.0, "x"):
        with pytest.raises(ValueError, match="hover thrust seed"):
            fol.seed_hover_thrust(bad)


def test_handover_active_from_begin_until_the_first_unblended_command():
    fol = Follower(FollowerConfig(), hover_thrust=0.49)
    fol.append_waypoint((0.0, 0.0, -1.0))
    assert not fol.handover_active
    fol.begin_handover(0.49, LEVEL, blend_s=0.1)
    assert fol.handover_active
    for k in range(5):  # elapsed 0, 0.02, ..., 0.08 s: still blending
        fol.tick(0.0 if k == 0 else DT, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0))
        assert fol.handover_active
    fol.tick(DT, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0))  # 0.1 s: the follower's own command
    assert not fol.handover_active
    fol.begin_handover(0.49, LEVEL, blend_s=1.0)
    fol.reset()  # a reset (failsafe, survey start) ends a hand-over
    assert not fol.handover_active


def test_handover_blend_takes_the_shorter_arc_for_a_sign_flipped_quaternion():
    tilted = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)  # 0.2 rad roll
    hb = HandoverBlend(0.5, LEVEL, 1.0)
    hb.apply(0.0, tuple(-c for c in tilted), 0.5)
    q, _ = hb.apply(0.5, tuple(-c for c in tilted), 0.5)
    assert q[0] > 0.99  # half-way to 0.2 rad roll, not through a full turn
    assert 2.0 * math.atan2(q[1], q[0]) == pytest.approx(0.1, abs=1e-3)
