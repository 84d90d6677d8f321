"""The follower flying the lagged point mass (issue 3): thesis Test 1 and Test 2 shapes."""

import math

import numpy as np
import pytest

from companion.config import FollowerConfig
from companion.follower import Follower
from testkit.closed_loop import fly, thesis_test1_waypoints, thesis_test2_waypoints
from testkit.point_mass import LaggedPointMass


@pytest.fixture(scope="module")
def test1():
    return thesis_test1_waypoints()


@pytest.fixture(scope="module")
def test2_short():
    start, wps = thesis_test2_waypoints()
    return start, wps[:25]  # shorter than the benchmark's 40 to keep the suite fast


def test_shapes():
    start, wps = thesis_test1_waypoints()
    assert start.tolist() == [-4.0, -5.0, -1.0] and wps[0].tolist() == [-3.0, -4.0, -1.0]
    assert np.all(wps[:, 2] == -1.0)
    radius = np.linalg.norm(wps[-5:, :2] - wps[-5:, :2].mean(axis=0), axis=1)
    assert np.allclose(radius, 1.3)
    s2, w2 = thesis_test2_waypoints()
    assert len(w2) == 40 and s2.tolist() == w2[0].tolist()
    steps = np.linalg.norm(np.diff(w2[:, :2], axis=0), axis=1)
    assert 0.5 < steps.min() and steps.max() < 2.1  # ~V_CLV apart, stretched by a = 2


def test_test1_at_0_7_meets_the_goal_and_beats_the_thesis_law(test1):
    start, wps = test1
    ours = fly(start, wps, FollowerConfig(v_des=0.7))
    thesis = fly(start, wps, FollowerConfig.thesis_law(v_des=0.7))
    assert ours.converged and thesis.converged
    assert ours.rmse <= 0.05
    assert ours.mean_speed >= 0.9 * 0.7
    assert thesis.rmse > 1.5 * ours.rmse  # the thesis law on this model: about 0.1 m
    # The path was flown to its end and the vehicle stays near the last target.
    assert ours.waiting[-1] and ours.error[-1] < 0.05


def test_test2_at_0_7(test2_short):
    run = fly(*test2_short, FollowerConfig(v_des=0.7))
    assert run.rmse <= 0.05 and run.mean_speed >= 0.63
    assert run.convergence_time == 0.0  # starts on the path


@pytest.mark.parametrize("shape", ["test1", "test2_short"])
def test_at_2_m_per_s(shape, request):
    start, wps = request.getfixturevalue(shape)
    run = fly(start, wps, FollowerConfig(v_des=2.0))
    assert run.rmse <= 0.15
    assert run.mean_speed >= 1.2
    assert run.max_error < 0.5


@pytest.mark.parametrize("factor, measured", [(0.7, False), (1.3, False), (0.7, True)])
def test_wrong_hover_thrust_is_learned_in_flight(test2_short, factor, measured):
    start, wps = test2_short
    veh = LaggedPointMass(position=start, hover_thrust=0.49)
    run = fly(start, wps, FollowerConfig(), vehicle=veh, assumed_hover_thrust=0.49 * factor,
              duration_s=10.0, use_measured_accel=measured)
    h = run.hover_thrust
    assert abs(h[0] - 0.49 * factor) < 1e-12
    assert np.all(np.abs(h[int(2.0 * 50):] - 0.49) < 0.01)  # within 2 % after 2 s
    # The thesis's vertical gains (Kp 4.5, Kv 1) are lightly damped: the altitude settles
    # within a few seconds of the estimate.
    assert np.abs(run.position[int(7.0 * 50):, 2] + 1.0).max() < 0.03


def test_streaming_waypoints_on_demand():
    """The mission's pattern: append a waypoint whenever less than 2 segments remain."""
    _, wps = thesis_test2_waypoints()
    veh = LaggedPointMass(position=wps[0])
    fol = Follower(FollowerConfig(v_des=0.7))
    fol.extend(wps[:3])
    nxt = 3
    errors = []
    for k in range(int(40 / 0.02)):
        if fol.remaining_segments < 2.0 and nxt < 30:
            fol.append_waypoint(wps[nxt])
            nxt += 1
        cmd = fol.tick(0.0 if k == 0 else 0.02, veh.position, veh.velocity)
        assert not cmd.waiting_at_end or nxt == 30
        veh.command(cmd.quaternion, cmd.thrust)
        veh.step(0.02)
        errors.append(cmd.position_error)
    assert nxt > 20  # waypoints were asked for as the path was flown
    assert math.sqrt(np.mean(np.square(errors))) < 0.05


def test_follower_refuses_nan_and_outputs_finite(test1):
    fol = Follower()
    fol.extend(test1[1])
    with pytest.raises(ValueError, match="position_ned"):
        fol.tick(0.02, (math.nan, 0.0, -1.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="velocity_ned"):
        fol.tick(0.02, (0.0, 0.0, -1.0), (0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match="dt"):
        fol.tick(math.nan, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        fol.append_waypoint((math.nan, 0.0, 0.0))
    rng = np.random.default_rng(3)
    for _ in range(200):  # wild but finite states: always a valid command
        cmd = fol.tick(float(rng.uniform(0, 0.5)), rng.normal(0, 100, 3), rng.normal(0, 30, 3))
        vals = [*cmd.quaternion, cmd.thrust, *cmd.u_des, cmd.gamma]
        assert all(math.isfinite(v) for v in vals)
        assert abs(np.linalg.norm(cmd.quaternion) - 1.0) < 1e-12
        assert 0.0 <= cmd.thrust <= 1.0 and np.linalg.norm(cmd.u_des) <= 3.0 + 1e-9


def test_no_waypoint_means_hold_here_and_reset_clears():
    fol = Follower()
    cmd = fol.tick(0.0, (1.0, 2.0, -1.5), (0.0, 0.0, 0.0))
    assert cmd.target_position == (1.0, 2.0, -1.5) and fol.waiting_at_end
    assert cmd.thrust == pytest.approx(0.49, abs=1e-9)
    fol.append_waypoint((3.0, 2.0, -1.5))
    fol.append_waypoint((5.0, 2.0, -1.5))
    assert fol.remaining_segments == 2.0 and not fol.waiting_at_end
    fol.reset(clear_path=True)
    assert fol.num_waypoints == 0 and fol.gamma == 0.0


@pytest.mark.parametrize("v_des", [0.7, 2.0])
def test_a_sharp_corner_from_a_repeated_waypoint(v_des):
    """A planner that stalls repeats a waypoint: the path gets a 90 deg corner (a cusp)."""
    wps = np.array([(0, 0, -1), (1, 0, -1), (2, 0, -1), (2, 0, -1), (2, 0, -1), (2, 1, -1),
                    (2, 2, -1), (2, 3, -1)], dtype=float)
    ours = fly(wps[0], wps, FollowerConfig(v_des=v_des))
    thesis = fly(wps[0], wps, FollowerConfig.thesis_law(v_des=v_des))
    assert ours.max_error < 0.15 and ours.rmse < 0.06
    assert thesis.max_error > 2 * ours.max_error
