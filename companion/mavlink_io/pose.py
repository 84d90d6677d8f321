"""Pose: what the control loop sees of the vehicle, and how it is assembled from MAVLink.

Assembly (pymavlink backend). ``LOCAL_POSITION_NED`` is the tick: each valid one yields one
``Pose`` with its position and velocity and its ``time_boot_ms`` as vehicle time; the attitude
is the latest valid ``ATTITUDE_QUATERNION`` (its own vehicle time is kept in
``attitude_time_s``). With ``source="odometry"`` the tick is ``ODOMETRY`` instead (position in
``MAV_FRAME_LOCAL_NED``/``LOCAL_FRD``; velocity rotated from body FRD to NED with the
message's own quaternion when ``child_frame_id`` is ``MAV_FRAME_BODY_FRD``).

Validity (refused frames are counted in ``PoseAssembler.dropped`` by reason and never reach
the control loop): non-finite position/velocity (``invalid_position``); non-finite or non-unit
(|q| outside 1 +- 0.05) or all-zero quaternion (``invalid_attitude``); vehicle time that does
not increase (``out_of_order``); no attitude yet (``no_attitude``). After
``reset_after_backwards`` consecutive backward stamps the assembler accepts the new time base
(an autopilot reboot) and counts ``time_reset``.
"""

from __future__ import annotations

import collections
import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Pose", "PoseAssembler", "frame_source"]

# Wire order of the payload's first fields (MAVLink 2 trims trailing zero bytes: padded back)
_LPN = struct.Struct("<I6f")       # LOCAL_POSITION_NED: time_boot_ms, x, y, z, vx, vy, vz
_ATT_Q = struct.Struct("<I4f")     # ATTITUDE_QUATERNION: time_boot_ms, q1..q4 (w, x, y, z)


def frame_source(frame: bytes) -> tuple[int, tuple[int, int]]:
    """(message id, (system id, component id)) of a MAVLink 2 or 1 frame."""
    if frame[0] == 0xFD:
        return frame[7] | (frame[8] << 8) | (frame[9] << 16), (frame[5], frame[6])
    return frame[5], (frame[3], frame[4])


def _payload(frame: bytes, size: int) -> bytes:
    """The first ``size`` payload bytes of a checked MAVLink 1 or 2 frame, zero-padded."""
    start = 10 if frame[0] == 0xFD else 6
    body = frame[start:start + frame[1]]
    return body if len(body) >= size else body + bytes(size - len(body))


@dataclass(frozen=True)
class Pose:
    """Vehicle state at one instant of vehicle time.

    time_s : vehicle time of the position sample (s since autopilot boot).
    position_ned : (3,) local NED position (m).
    velocity_ned : (3,) local NED velocity (m/s).
    q_wxyz : (4,) unit Hamilton quaternion, body FRD -> NED, [w, x, y, z].
    attitude_time_s : vehicle time of the attitude sample (s).
    received_monotonic_s : host ``time.monotonic()`` at which the tick's datagram reached the
        socket (kernel receive stamp where the backend has one); link health and latency only.
    """

    time_s: float
    position_ned: np.ndarray
    velocity_ned: np.ndarray
    q_wxyz: np.ndarray
    attitude_time_s: float
    received_monotonic_s: float


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def _unit_quaternion(w: float, x: float, y: float, z: float) -> np.ndarray | None:
    isfinite = math.isfinite
    if not (isfinite(w) and isfinite(x) and isfinite(y) and isfinite(z)):
        return None
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not 0.95 <= n <= 1.05:
        return None
    return np.array((w / n, x / n, y / n, z / n))


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate ``v`` from body to world with the unit quaternion ``q`` [w, x, y, z]."""
    w, x, y, z = q
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return r @ v


class PoseAssembler:
    """Turn pymavlink messages into ``Pose`` values (see module docstring)."""

    def __init__(self, source: str = "local_position", reset_after_backwards: int = 50) -> None:
        if source not in ("local_position", "odometry"):
            raise ValueError(f"pose source {source!r}: expected local_position or odometry")
        self.source = source
        self.reset_after_backwards = reset_after_backwards
        self.dropped: collections.Counter[str] = collections.Counter()
        self._q: np.ndarray | None = None
        self._q_time = -math.inf
        self._last_time_ms: int | None = None
        self._backwards = 0
        self.accepted = 0

    def attitude(self, msg: Any) -> None:
        """Take an ATTITUDE_QUATERNION (q1..q4 = w, x, y, z)."""
        self._attitude(msg.time_boot_ms, msg.q1, msg.q2, msg.q3, msg.q4)

    def attitude_frame(self, frame: bytes) -> None:
        """Take an ATTITUDE_QUATERNION from its checked raw frame (no pymavlink object)."""
        self._attitude(*_ATT_Q.unpack_from(_payload(frame, _ATT_Q.size)))

    def local_position_frame(self, frame: bytes, now_monotonic: float) -> Pose | None:
        """Take a LOCAL_POSITION_NED from its checked raw frame; the new Pose or None."""
        if self.source != "local_position":
            return None
        return self._local_position(*_LPN.unpack_from(_payload(frame, _LPN.size)), now_monotonic)

    def _attitude(self, time_ms: int, w: float, x: float, y: float, z: float) -> None:
        q = _unit_quaternion(w, x, y, z)
        if q is None:
            self.dropped["invalid_attitude"] += 1
            return
        t = time_ms / 1000.0
        if t < self._q_time:
            self.dropped["attitude_out_of_order"] += 1
            return
        self._q, self._q_time = q, t

    def _stamp_ok(self, time_ms: int) -> bool:
        last = self._last_time_ms
        if last is not None and time_ms <= last:
            self._backwards += 1
            if self._backwards < self.reset_after_backwards or time_ms == last:
                self.dropped["out_of_order"] += 1
                return False
            self.dropped["time_reset"] += 1
            self._q_time = -math.inf
        self._backwards = 0
        return True

    def local_position(self, msg: Any, now_monotonic: float) -> Pose | None:
        """Take a LOCAL_POSITION_NED; return the new Pose or None if refused."""
        if self.source != "local_position":
            return None
        return self._local_position(msg.time_boot_ms, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz,
                                    now_monotonic)

    def _local_position(self, time_ms: int, x: float, y: float, z: float, vx: float, vy: float,
                        vz: float, now_monotonic: float) -> Pose | None:
        isfinite = math.isfinite
        if not (isfinite(x) and isfinite(y) and isfinite(z) and isfinite(vx) and isfinite(vy)
                and isfinite(vz)):
            self.dropped["invalid_position"] += 1
            return None
        if self._q is None:
            self.dropped["no_attitude"] += 1
            return None
        if not self._stamp_ok(time_ms):
            return None
        self._last_time_ms = time_ms
        self.accepted += 1
        return Pose(time_ms / 1000.0, np.array((x, y, z)), np.array((vx, vy, vz)), self._q,
                    self._q_time, now_monotonic)

    def odometry(self, msg: Any, now_monotonic: float) -> Pose | None:
        """Take an ODOMETRY (time_usec); return the new Pose or None if refused."""
        if self.source != "odometry":
            return None
        if msg.frame_id not in (1, 20):  # MAV_FRAME_LOCAL_NED, MAV_FRAME_LOCAL_FRD
            self.dropped["odometry_frame"] += 1
            return None
        q = _unit_quaternion(*msg.q)
        if q is None:
            self.dropped["invalid_attitude"] += 1
            return None
        if not _finite(msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz):
            self.dropped["invalid_position"] += 1
            return None
        time_ms = msg.time_usec // 1000
        if not self._stamp_ok(time_ms):
            return None
        self._last_time_ms = time_ms
        v = np.array((msg.vx, msg.vy, msg.vz))
        if msg.child_frame_id in (8, 12):  # MAV_FRAME_BODY_NED (legacy), MAV_FRAME_BODY_FRD
            v = _rotate(q, v)
        self._q, self._q_time = q, msg.time_usec / 1e6
        self.accepted += 1
        return Pose(msg.time_usec / 1e6, np.array((msg.x, msg.y, msg.z)), v, q,
                    msg.time_usec / 1e6, now_monotonic)
