"""Unsigned fast frames of the hot telemetry streams (pose at 30-100 Hz, x100 real time).

Same content as ``Telemetry``'s message builders, packed straight to wire bytes by
``mavwire.packing.FrameWriter`` (no pymavlink message object, no field sort).  ODOMETRY has 42
covariance floats and five constant trailing fields: its payload is one precomputed
``struct`` for the 14 changing values followed by the constant tail packed once at start-up
(about 2 us a frame instead of ~20 us through pymavlink).  All pose messages of one tick report
the estimate ``Telemetry.pose`` sampled once for that tick.
"""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import common as mavlink2

from mavwire.frames import euler_from_quat

__all__ = ["fast_frames", "odometry_values", "highres_imu_head", "ODOMETRY_TAIL",
           "HIGHRES_IMU_TAIL"]

M = mavlink2
# pose_covariance[0] = velocity_covariance[0] = NaN (unknown), frame LOCAL_NED, child BODY_FRD,
# reset_counter 0, estimator type NAIVE, quality 100 %
ODOMETRY_TAIL = ([math.nan] + [0.0] * 20, [math.nan] + [0.0] * 20, M.MAV_FRAME_LOCAL_NED,
                 M.MAV_FRAME_BODY_FRD, 0, M.MAV_ESTIMATOR_TYPE_NAIVE, 100)


# temperature (deg C), fields_updated (all 13 fields), IMU id
HIGHRES_IMU_TAIL = (25.0, 0x1FFF, 0)
_G = 9.80665


def highres_imu_head(pose, time_usec: int, home_alt_m: float) -> tuple:
    """HIGHRES_IMU's changing fields: gyro = body rates; accelerometer = gravity's specific
    force R^T (0, 0, -g) in body FRD (the stub has no accelerometer model); fixed field
    (gauss), 1013.25 hPa, and the pressure altitude = AMSL altitude."""
    p, _, q, r = pose
    w, x, y, z = q
    return (time_usec, -_G * 2 * (x * z - w * y), -_G * 2 * (y * z + w * x),
            -_G * (1 - 2 * (x * x + y * y)), r[0], r[1], r[2], 0.21, 0.0, 0.43, 1013.25, 0.0,
            home_alt_m - p[2])


def odometry_values(pose, time_usec: int) -> tuple:
    """ODOMETRY's changing fields in wire order: time, NED position, q, body-FRD velocity
    (R^T v), body rates (SPEC §9 frames)."""
    p, v, q, r = pose
    w, x, y, z = q
    v0, v1, v2 = v[0], v[1], v[2]
    return (time_usec, p[0], p[1], p[2], w, x, y, z,
            (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y + w * z) * v1 + 2 * (x * z - w * y) * v2,
            2 * (x * y - w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z + w * x) * v2,
            2 * (x * z + w * y) * v0 + 2 * (y * z - w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2,
            r[0], r[1], r[2])


class _HeadAndTail:
    """Stands in for a message class in ``FrameWriter.frame``: packs the changing head with a
    precomputed ``struct`` and appends the constant tail, packed once."""

    def __init__(self, cls, head_format: str, tail_format: str, tail_values: tuple):
        self.id, self.crc_extra = cls.id, cls.crc_extra
        flat = []
        for v in tail_values:
            flat.extend(v if isinstance(v, list) else [v])
        self._tail = struct.pack("<" + tail_format, *flat)
        self._pack = struct.Struct(head_format).pack
        self.unpacker = self

    def pack(self, *head_values) -> bytes:
        return self._pack(*head_values) + self._tail


_ODOMETRY = _HeadAndTail(M.MAVLink_odometry_message, "<Q13f", "42f4Bb", ODOMETRY_TAIL)
_HIGHRES_IMU = _HeadAndTail(M.MAVLink_highres_imu_message, "<Q12f", "fHB", HIGHRES_IMU_TAIL)


def fast_frames(tel, writer) -> dict:
    """name -> callable returning the frame bytes of that stream now (``tel``: Telemetry)."""
    lpn = M.MAVLink_local_position_ned_message
    aq = M.MAVLink_attitude_quaternion_message
    att = M.MAVLink_attitude_message
    frame = writer.frame

    def local_position_ned():
        p, v, _, _ = tel.pose
        return frame(lpn, tel.ms(), p[0], p[1], p[2], v[0], v[1], v[2])

    def attitude_quaternion():
        _, _, q, r = tel.pose
        return frame(aq, tel.ms(), q[0], q[1], q[2], q[3], r[0], r[1], r[2], 0.0, 0.0, 0.0, 0.0)

    def attitude():
        _, _, q, r = tel.pose
        roll, pitch, yaw = euler_from_quat(q)
        return frame(att, tel.ms(), roll, pitch, yaw, r[0], r[1], r[2])

    def odometry():
        return frame(_ODOMETRY, *odometry_values(tel.pose, tel.us()))

    def highres_imu():
        return frame(_HIGHRES_IMU, *highres_imu_head(tel.pose, tel.us(), tel.alt0))

    out = {"local_position_ned": local_position_ned, "attitude_quaternion": attitude_quaternion,
           "attitude": attitude, "odometry": odometry, "highres_imu": highres_imu}
    for name, cls, values in (
            ("altitude", M.MAVLink_altitude_message, tel.altitude_values),
            ("gps_raw_int", M.MAVLink_gps_raw_int_message, tel.gps_raw_int_values),
            ("vfr_hud", M.MAVLink_vfr_hud_message, tel.vfr_hud_values)):
        out[name] = _wire_ordered(writer, cls, values)
    return out


def _wire_ordered(writer, cls, values):
    """Fast frame of ``cls`` from ``values()`` in declaration order (no array fields)."""
    order = [cls.fieldnames.index(n) for n in cls.ordered_fieldnames]

    def frame():
        v = values()
        return writer.frame(cls, *[v[i] for i in order])
    return frame
