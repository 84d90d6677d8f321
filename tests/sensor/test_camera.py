"""Issue 15: the camera's ground quadrilateral against a hand-computed case (SPEC §10)."""

import math

import numpy as np
import pytest

from companion.sensor import Camera, Detection, Footprint, PoseSensor, footprint_at, rpy_from_quaternion
from companion.sensor.polygon import counter_clockwise

H, HFOV, VFOV, TILT, YAW = 10.0, 60.0, 45.0, 20.0, 30.0


def hand_quad():
    """The corners by hand: a pinhole corner ray makes the angle ``TILT +- VFOV/2`` with the
    vertical in the forward-down plane, so it lands ``H tan(TILT +- VFOV/2)`` ahead; its right
    offset is ``tan(HFOV/2)`` per unit along the optical axis, which is
    ``H cos(VFOV/2) / cos(TILT +- VFOV/2)`` long when it meets the ground. Then yaw: north =
    fwd cos(yaw) - right sin(yaw), east = fwd sin(yaw) + right cos(yaw)."""
    t, v2, h2, y = (math.radians(a) for a in (TILT, VFOV / 2, HFOV / 2, YAW))
    out = []
    for sv in (+1, -1):  # far edge, near edge
        fwd = H * math.tan(t + sv * v2)
        right = H * math.tan(h2) * math.cos(v2) / math.cos(t + sv * v2)
        for sh in (+1, -1):
            f, r = fwd, sh * right
            out.append((f * math.cos(y) - r * math.sin(y), f * math.sin(y) + r * math.cos(y)))
    return np.array(out)


def as_set(q):
    """The corners as one flat list, sorted (the order of the vertices does not matter)."""
    return [v for corner in sorted(map(tuple, np.round(np.asarray(q, dtype=float), 9))) for v in corner]


def test_forward_pitched_camera_quad_matches_the_hand_computation():
    cam = Camera(HFOV, VFOV, TILT, altitude_m=H)
    quad = cam.ground_quad(H, (0.0, 0.0, math.radians(YAW)))
    assert as_set(quad) == pytest.approx(as_set(hand_quad()), abs=1e-9)
    far = hand_quad()[0]
    assert far == pytest.approx([4.3183, 10.8471], abs=1e-3)  # 9.163 m ahead, 7.235 m right, turned 30 deg


def test_gimballed_camera_ignores_body_roll_and_pitch_but_not_yaw():
    gim = Camera(HFOV, VFOV, TILT, gimballed=True, altitude_m=H)
    fixed = Camera(HFOV, VFOV, TILT, gimballed=False, altitude_m=H)
    rpy = (math.radians(10), math.radians(-15), math.radians(YAW))
    assert as_set(gim.ground_quad(H, rpy)) == pytest.approx(as_set(hand_quad()), abs=1e-9)
    assert not np.allclose(as_set(fixed.ground_quad(H, rpy)), as_set(hand_quad()), atol=0.1)


def test_body_pitch_adds_to_the_mount_tilt():
    """A body-fixed down camera with the nose 20 deg up looks like a 20 deg mount at yaw 0."""
    down = Camera(HFOV, VFOV, 0.0, altitude_m=H)
    tilted = Camera(HFOV, VFOV, TILT, altitude_m=H)
    a = down.ground_quad(H, (0.0, math.radians(TILT), 0.0))
    b = tilted.ground_quad(H, (0.0, 0.0, 0.0))
    assert as_set(a) == pytest.approx(as_set(b), abs=1e-9)


def test_down_camera_is_the_centred_rectangle():
    cam = Camera(HFOV, VFOV, 0.0, altitude_m=H)
    w, l = 2 * H * math.tan(math.radians(HFOV / 2)), 2 * H * math.tan(math.radians(VFOV / 2))
    assert cam.swath == pytest.approx(w) and cam.area == pytest.approx(w * l)
    assert cam.reach == pytest.approx(math.hypot(w / 2, l / 2))


def test_rays_above_the_horizon_are_clipped_at_the_max_range():
    cam = Camera(HFOV, VFOV, 80.0, altitude_m=H, max_range_m=50.0)  # the top rays point above the horizon
    q = cam.ground_quad(H)
    d = np.hypot(q[:, 0], q[:, 1])
    assert np.all(np.isfinite(q)) and d.max() == pytest.approx(50.0)
    near = H * math.tan(math.radians(80.0 - VFOV / 2))
    assert q[:, 0].min() == pytest.approx(near, rel=1e-9)  # the near edge still meets the ground


def test_weights_are_the_detection_probability_inside_the_quad():
    det = Detection(p_max=0.9, half_range_m=10.0, incidence_exponent=1.0)
    cam = Camera(HFOV, VFOV, 0.0, detection=det, altitude_m=H)
    view = cam.at(H, (0.0, 0.0, 0.0), 0.0)
    assert isinstance(view, Footprint) and isinstance(cam, PoseSensor) and isinstance(cam, Footprint)
    w = view.weights(np.array([0.0, 3.0, 0.0, 20.0]), np.array([0.0, 4.0, 5.7, 0.0]), 0.01)
    R = math.sqrt(H * H + 25.0)
    assert w[0] == pytest.approx(0.9 / 2.0)  # straight below: R = H = R_half, cos = 1
    assert w[1] == pytest.approx(0.9 / (1 + (R / 10.0) ** 2) * H / R)
    assert 0 < w[2] and w[3] == 0.0  # inside near the rim (5.77 m); outside


def test_footprint_at_a_quaternion_pose():
    cam = Camera(HFOV, VFOV, TILT, altitude_m=H)
    y = math.radians(YAW)
    q = [math.cos(y / 2), 0.0, 0.0, math.sin(y / 2)]
    rpy = rpy_from_quaternion(q)
    assert rpy == pytest.approx([0.0, 0.0, y])
    view = footprint_at(cam, H, rpy)
    assert as_set(view.quad) == pytest.approx(as_set(hand_quad()), abs=1e-9)


def test_camera_swept_follows_the_segment_heading():
    cam = Camera(HFOV, VFOV, TILT, altitude_m=H)
    seg = np.array([0.0, 20.0])  # flying east: the camera looks east, 9 m ahead at the far edge
    ahead = cam.swept(np.array(0.0), np.array(20.0 + 8.0), seg)
    behind = cam.swept(np.array(0.0), np.array(-2.0), seg)
    abeam = cam.swept(np.array(-6.0), np.array(10.0), seg)  # 6 m to the left: within 7.2 m at the far edge
    assert ahead > 0 and behind == 0 and abeam > 0
    batch = cam.swept(np.zeros((2, 1, 1)), np.array([28.0, -2.0])[:, None, None], np.array([seg, seg])[:, None, None, :])
    assert batch.reshape(-1) == pytest.approx([float(ahead), float(behind)])


def test_counter_clockwise_orders_any_quad():
    q = Camera(HFOV, VFOV, TILT).ground_quad(1.0)
    a = counter_clockwise(q)
    b = counter_clockwise(q[::-1])
    assert as_set(a) == as_set(b)


@pytest.mark.parametrize("kw", [{"hfov_deg": 0}, {"vfov_deg": 180}, {"mount_pitch_deg": 95}, {"altitude_m": -1}])
def test_bad_camera_parameters_are_refused(kw):
    args = {"hfov_deg": 60, "vfov_deg": 45} | kw
    with pytest.raises(ValueError):
        Camera(**args)
