"""A pinhole camera's ground footprint (issue 15; SPEC §10): the quadrilateral where the four
corner rays of the frustum, after the mount and body rotations, meet the ground plane; rays at
or above the horizon (or meeting the ground beyond ``max_range_m``) are clipped at the maximum
range along their horizontal direction. Inside it the weight is the detection probability
(``companion.sensor.detection``). Pure numerics.

Frames: the camera looks along body down (FRD +z) with the image's top towards body forward
and its right towards body right; ``mount_pitch_deg`` tilts the optical axis forward of nadir
(0: a down camera, 90: looking at the horizon), a rotation about body +y. A body-fixed camera
then turns with the body (roll, pitch, yaw: R = Rz Ry Rx, body FRD -> NED); a gimballed one is
held level (only the vehicle's yaw turns it).

As a plain ``Footprint`` (what the rasterizers see without a pose) a ``Camera`` is its view
flown level at ``altitude_m`` at speed 0: ``weights`` with yaw 0 (forward = north), ``swept``
with the yaw along each segment (the camera's yaw follows the path: ``YawPlanner("path")``).
"""

from __future__ import annotations

import math

import numpy as np

from companion.sensor.detection import Detection
from companion.sensor.looks import check_looks
from companion.sensor.polygon import counter_clockwise, rotate_ne, shoelace_area, signed_inside
from companion.sensor.pose import rotation_rpy

__all__ = ["Camera", "CameraView"]

def _weights(camera: "Camera", quad, altitude, speed, d_north, d_east, edge):
    """Anti-aliased inside share of the quad(s) times the detection probability."""
    dn = np.asarray(d_north, dtype=float)
    de = np.asarray(d_east, dtype=float)
    inside = np.clip(signed_inside(dn, de, quad) / edge + 0.5, 0.0, 1.0)
    d = np.hypot(dn, de)
    h = np.asarray(altitude, dtype=float)
    p = camera.detection.probability(np.sqrt(h * h + d * d), np.arctan2(d, h), speed)
    return inside * p


def _swept(camera: "Camera", quad, altitude, speed, d_north, d_east, segment):
    """Max over sensor positions along ``segment`` of the (hard-rimmed) weights."""
    seg = np.asarray(segment, dtype=float)
    L = np.hypot(seg[..., 0], seg[..., 1])
    step = max(0.25 * min(camera.swath_at(altitude), camera.length_at(altitude)), 1e-3)
    n = int(min(np.ceil(float(np.max(L)) / step), 400)) + 1
    best = np.zeros(np.broadcast(np.asarray(d_north), np.asarray(d_east), seg[..., 0]).shape)
    for t in np.linspace(0.0, 1.0, n) if n > 1 else (0.0,):
        w = _weights(camera, quad, altitude, speed, d_north - t * seg[..., 0], d_east - t * seg[..., 1], 1e-9)
        best = np.maximum(best, w)
    return best


class Camera:
    """A pinhole camera (module docstring) flown at ``altitude_m``; ``hfov_deg`` across
    (body right), ``vfov_deg`` along (body forward)."""

    def __init__(self, hfov_deg: float, vfov_deg: float, mount_pitch_deg: float = 0.0, gimballed: bool = False,
                 detection: Detection | None = None, altitude_m: float = 1.0, max_range_m: float = 100.0,
                 looks: str = "passes"):
        for name, v, lo, hi in (("hfov_deg", hfov_deg, 0.0, 179.0), ("vfov_deg", vfov_deg, 0.0, 179.0),
                                ("mount_pitch_deg", mount_pitch_deg, -90.0, 90.0)):
            if not (math.isfinite(float(v)) and lo <= float(v) <= hi) or (name != "mount_pitch_deg" and v <= 0):
                raise ValueError(f"camera {name} must be in ({lo:g}, {hi:g}], got {v!r}")
        if not (math.isfinite(float(altitude_m)) and altitude_m > 0):
            raise ValueError(f"camera altitude_m must be > 0, got {altitude_m!r}")
        if not (math.isfinite(float(max_range_m)) and max_range_m > 0):
            raise ValueError(f"camera max_range_m must be > 0, got {max_range_m!r}")
        self.hfov = math.radians(float(hfov_deg))
        self.vfov = math.radians(float(vfov_deg))
        self.mount_pitch = math.radians(float(mount_pitch_deg))
        self.gimballed = bool(gimballed)
        self.detection = detection if detection is not None else Detection()
        self._altitude = float(altitude_m)
        self.max_range_m = float(max_range_m)
        self.looks = check_looks(looks)
        self._view = CameraView(self, self._altitude, (0.0, 0.0, 0.0), 0.0)

    def __repr__(self) -> str:
        return (f"Camera(hfov={math.degrees(self.hfov):g}, vfov={math.degrees(self.vfov):g}, "
                f"mount_pitch={math.degrees(self.mount_pitch):g}, gimballed={self.gimballed}, "
                f"altitude_m={self._altitude:g})")

    # -- the PoseSensor contract --------------------------------------------------------------
    @property
    def altitude_m(self) -> float:
        return self._altitude

    @property
    def max_useful_speed(self) -> float:
        return self.detection.max_useful_speed

    def at(self, altitude_m: float, rpy=(0.0, 0.0, 0.0), speed: float = 0.0) -> "CameraView":
        return CameraView(self, altitude_m, rpy, speed)

    def at_altitude(self, altitude_m: float) -> "Camera":
        return Camera(math.degrees(self.hfov), math.degrees(self.vfov), math.degrees(self.mount_pitch),
                      self.gimballed, self.detection, altitude_m, self.max_range_m, self.looks)

    def weights_at(self, d_north, d_east, edge: float, altitude_m, rpy, speed) -> np.ndarray:
        h = np.asarray(altitude_m, dtype=float)
        quad = counter_clockwise(self.ground_quad(h, rpy))
        return _weights(self, quad, h, speed, d_north, d_east, edge)

    def reach_at(self, altitude_m, rpy) -> float:
        q = self.ground_quad(np.asarray(altitude_m, dtype=float), rpy)
        return float(np.hypot(q[..., 0], q[..., 1]).max())

    # -- geometry -----------------------------------------------------------------------------
    def corner_rays(self, rpy) -> np.ndarray:
        """Unit NED directions of the four corner rays (..., 4, 3) for attitude(s) ``rpy``
        (..., 3): top-right, bottom-right, bottom-left, top-left of the image."""
        a = np.asarray(rpy, dtype=float)
        roll, pitch, yaw = a[..., 0], a[..., 1], a[..., 2]
        if self.gimballed:
            roll, pitch = np.zeros_like(roll), np.zeros_like(pitch)
        th, tv = math.tan(self.hfov / 2), math.tan(self.vfov / 2)
        # camera frame: axis = body down, image up = body forward, image right = body right
        cam = np.array([[tv, th, 1.0], [-tv, th, 1.0], [-tv, -th, 1.0], [tv, -th, 1.0]])
        cm, sm = math.cos(self.mount_pitch), math.sin(self.mount_pitch)
        mount = np.array([[cm, 0.0, sm], [0.0, 1.0, 0.0], [-sm, 0.0, cm]])  # about body +y
        body = cam @ mount.T
        rays = np.einsum("...ij,kj->...ki", rotation_rpy(roll, pitch, yaw), body)
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)

    def ground_quad(self, altitude_m, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
        """SPEC §10: the (north, east) offsets (..., 4, 2) from the point below the camera where
        the corner rays meet the ground ``altitude_m`` below, clipped at ``max_range_m``."""
        rays = self.corner_rays(rpy)
        h = np.asarray(altitude_m, dtype=float)[..., None]
        horiz = rays[..., :2]
        hn = np.linalg.norm(horiz, axis=-1)
        down = rays[..., 2]
        dist = np.where(down > 1e-9, h * hn / np.maximum(down, 1e-9), np.inf)
        scale = np.where(dist <= self.max_range_m, h / np.maximum(down, 1e-9), self.max_range_m / np.maximum(hn, 1e-12))
        return horiz * scale[..., None]

    def swath_at(self, altitude_m) -> float:
        """Across-track width (m) of the strip swept flying level and straight."""
        q = self.ground_quad(float(np.max(altitude_m)))
        return float(q[:, 1].max() - q[:, 1].min())

    def length_at(self, altitude_m) -> float:
        q = self.ground_quad(float(np.max(altitude_m)))
        return float(q[:, 0].max() - q[:, 0].min())

    # -- the Footprint contract (level at altitude_m, speed 0) --------------------------------
    @property
    def reach(self) -> float:
        return self._view.reach

    @property
    def swath(self) -> float:
        return self._view.swath

    @property
    def area(self) -> float:
        return self._view.area

    def weights(self, d_north, d_east, edge: float) -> np.ndarray:
        return self._view.weights(d_north, d_east, edge)

    def swept(self, d_north, d_east, segment) -> np.ndarray:
        """The detection probability seen along ``segment`` with the camera's yaw along it."""
        seg = np.asarray(segment, dtype=float)
        quad0 = counter_clockwise(self.ground_quad(self._altitude))
        yaw = np.arctan2(seg[..., 1], seg[..., 0])
        quad = rotate_ne(quad0, np.asarray(yaw)[..., None])
        return _swept(self, quad, self._altitude, 0.0, d_north, d_east, seg)


class CameraView:
    """The footprint of a ``Camera`` from one pose (altitude m, roll/pitch/yaw rad, ground
    speed m/s): a ``Footprint`` in the map plane around the point below the camera."""

    def __init__(self, camera: Camera, altitude_m: float, rpy, speed: float = 0.0):
        if not (math.isfinite(float(altitude_m)) and altitude_m > 0):
            raise ValueError(f"camera altitude must be > 0, got {altitude_m!r}")
        self.camera = camera
        self.altitude_m = float(altitude_m)
        self.rpy = np.asarray(rpy, dtype=float).reshape(3)
        self.speed = float(speed)
        self.quad = counter_clockwise(camera.ground_quad(self.altitude_m, self.rpy))
        self._reach = float(np.hypot(self.quad[:, 0], self.quad[:, 1]).max())

    @property
    def reach(self) -> float:
        return self._reach

    @property
    def swath(self) -> float:
        q = rotate_ne(self.quad, -self.rpy[2])  # in the heading frame
        return float(q[:, 1].max() - q[:, 1].min())

    @property
    def area(self) -> float:
        return float(abs(shoelace_area(self.quad)))

    def weights(self, d_north, d_east, edge: float) -> np.ndarray:
        return _weights(self.camera, self.quad, self.altitude_m, self.speed, d_north, d_east, edge)

    def swept(self, d_north, d_east, segment) -> np.ndarray:
        """The detection probability seen while this pose translates along ``segment``."""
        return _swept(self.camera, self.quad, self.altitude_m, self.speed, d_north, d_east, segment)
