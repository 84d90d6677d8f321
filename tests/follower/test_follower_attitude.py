"""acceleration_to_attitude (eq. 3.40-3.46, pitch erratum) and the hover-thrust estimator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from companion.follower.attitude import (
    GRAVITY,
    HoverThrustEstimator,
    acceleration_to_attitude,
    quaternion_from_euler,
)

G = GRAVITY


def forward_model(cmd, mass, hover, yaw):
    """Eq. 3.38 written independently: p'' = -(Z/m) R e3 + g e3, R = Rz Ry Rx, linear thrust."""
    z = cmd.thrust / hover * mass * G
    r = Rotation.from_euler("ZYX", [yaw, cmd.pitch, cmd.roll]).as_matrix()
    return -(z / mass) * r[:, 2] + np.array([0.0, 0.0, G])


@settings(max_examples=300, deadline=None)
@given(
    a=st.tuples(st.floats(-6, 6), st.floats(-6, 6), st.floats(-4, 4)),
    yaw=st.floats(-math.pi, math.pi),
    mass=st.floats(0.3, 5.0),
    hover=st.floats(0.2, 0.7),
)
def test_forward_model_gives_back_u_des(a, yaw, mass, hover):
    u = np.array(a)
    max_tilt = math.radians(35.0)
    tilt = math.atan2(math.hypot(u[0], u[1]), G - u[2])
    thrust = hover * math.sqrt(u[0] ** 2 + u[1] ** 2 + (G - u[2]) ** 2) / G
    if tilt > max_tilt - 1e-9 or not 0.05 < thrust < 0.95:
        return  # outside the limits: covered by the limit tests
    cmd = acceleration_to_attitude(u, yaw, mass, hover, max_tilt=max_tilt)
    assert not cmd.limited
    np.testing.assert_allclose(forward_model(cmd, mass, hover, yaw), u, atol=1e-9)
    np.testing.assert_allclose(cmd.acceleration_ned, u, atol=1e-9)
    assert cmd.collective == pytest.approx(cmd.thrust / hover * mass * G, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(
    roll=st.floats(-1.5, 1.5), pitch=st.floats(-1.5, 1.5), yaw=st.floats(-math.pi, math.pi)
)
def test_quaternion_agrees_with_scipy(roll, pitch, yaw):
    q = quaternion_from_euler(roll, pitch, yaw)
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    ref = np.array([w, x, y, z])
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    assert min(np.abs(np.array(q) - ref).max(), np.abs(np.array(q) + ref).max()) < 1e-12


def test_command_quaternion_matches_its_euler_angles():
    cmd = acceleration_to_attitude((1.0, -0.7, 0.3), 0.4, 1.0, 0.49)
    r_q = Rotation.from_quat([*cmd.quaternion[1:], cmd.quaternion[0]]).as_matrix()
    r_e = Rotation.from_euler("ZYX", [0.4, cmd.pitch, cmd.roll]).as_matrix()
    np.testing.assert_allclose(r_q, r_e, atol=1e-12)


def test_hover_is_level_at_hover_thrust():
    cmd = acceleration_to_attitude((0.0, 0.0, 0.0), 0.0, 1.0, 0.49)
    assert cmd.thrust == pytest.approx(0.49, rel=1e-12)
    assert cmd.roll == 0.0 and cmd.pitch == 0.0
    assert cmd.quaternion == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-15)


def test_north_acceleration_pitches_nose_down_east_rolls_right():
    north = acceleration_to_attitude((2.0, 0.0, 0.0), 0.0, 1.0, 0.5)
    east = acceleration_to_attitude((0.0, 2.0, 0.0), 0.0, 1.0, 0.5)
    assert north.pitch < 0 and north.roll == pytest.approx(0.0, abs=1e-15)
    assert north.pitch == pytest.approx(-math.atan2(2.0, G), rel=1e-12)
    assert east.roll > 0 and east.roll == pytest.approx(math.asin(2.0 / math.hypot(2.0, G)))


def test_tilt_limit_keeps_vertical_component():
    cmd = acceleration_to_attitude((30.0, 0.0, 0.0), 0.0, 1.0, 0.49, max_tilt=math.radians(30))
    assert cmd.limited
    tilt = math.acos(math.cos(cmd.roll) * math.cos(cmd.pitch))
    assert tilt == pytest.approx(math.radians(30), rel=1e-12)
    assert cmd.acceleration_ned[2] == pytest.approx(0.0, abs=1e-12)  # altitude kept
    assert cmd.acceleration_ned[0] == pytest.approx(G * math.tan(math.radians(30)), rel=1e-12)


def test_thrust_limits_clip():
    up = acceleration_to_attitude((0.0, 0.0, -50.0), 0.0, 1.0, 0.49, thrust_max=0.9)
    down = acceleration_to_attitude((0.0, 0.0, 50.0), 0.0, 1.0, 0.49, thrust_min=0.1)
    assert up.thrust == 0.9 and up.limited
    assert down.thrust == pytest.approx(0.1) and down.limited
    assert abs(down.pitch) < 1e-12 and abs(down.roll) < 1e-12


@settings(max_examples=200, deadline=None)
@given(
    a=st.tuples(*(st.floats(-1e12, 1e12),) * 3),
    yaw=st.floats(-1e3, 1e3),
)
def test_output_is_always_finite(a, yaw):
    cmd = acceleration_to_attitude(a, yaw, 1.0, 0.49)
    vals = [cmd.roll, cmd.pitch, cmd.yaw, cmd.thrust, *cmd.quaternion, *cmd.acceleration_ned]
    assert all(math.isfinite(v) for v in vals)
    assert 0.05 <= cmd.thrust <= 0.95
    assert math.acos(min(1.0, math.cos(cmd.roll) * math.cos(cmd.pitch))) <= math.radians(35) + 1e-9


@pytest.mark.parametrize(
    "args",
    [
        ((math.nan, 0, 0), 0.0, 1.0, 0.5),
        ((0, math.inf, 0), 0.0, 1.0, 0.5),
        ((0, 0, 0), math.nan, 1.0, 0.5),
        ((0, 0, 0), 0.0, math.nan, 0.5),
        ((0, 0, 0), 0.0, 1.0, math.inf),
        ((0, 0, 0), 0.0, -1.0, 0.5),
        ((0, 0, 0), 0.0, 1.0, 1.5),
    ],
)
def test_bad_inputs_raise(args):
    with pytest.raises(ValueError):
        acceleration_to_attitude(*args)


def simulate_vertical(estimator, true_hover, seconds=5.0, dt=0.02):
    """Hold altitude with a thrust that uses the estimate; the true hover thrust differs."""
    z = vz = 0.0
    history = []
    for k in range(int(seconds / dt)):
        thrust = estimator.hover_thrust * (1.0 - (-2.0 * z - 1.5 * vz) / G)  # PD on altitude
        az = G - G * thrust / true_hover
        vz += az * dt
        z += vz * dt
        estimator.update(dt, thrust, az + 0.05 * math.sin(7.0 * k * dt))  # a little noise
        history.append(estimator.hover_thrust)
    return np.array(history)


@pytest.mark.parametrize("error", [-0.3, 0.3])
def test_hover_estimator_converges_from_30_percent(error):
    true = 0.49
    est = HoverThrustEstimator(true * (1 + error))
    h = simulate_vertical(est, true)
    assert abs(h[int(2.0 / 0.02)] - true) < 0.02 * true  # within 2 % after 2 s
    assert abs(h[-1] - true) < 0.005 * true


def test_hover_estimator_refuses_nan_and_bad_bounds():
    est = HoverThrustEstimator(0.5)
    with pytest.raises(ValueError):
        est.update(0.02, math.nan, 0.0)
    with pytest.raises(ValueError):
        HoverThrustEstimator(0.97)  # outside the default clamps 0.05-0.95
    with pytest.raises(ValueError):
        HoverThrustEstimator(0.04)
    est.update(0.02, 0.5, 1e9)  # an outlier is bounded and clamped
    assert 0.05 <= est.hover_thrust <= 0.95
