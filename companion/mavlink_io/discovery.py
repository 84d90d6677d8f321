"""Which system is the autopilot: a consistent HEARTBEAT stream, not the first frame (issue 14).

A candidate is a (system, component) whose HEARTBEAT names a real autopilot (not
MAV_AUTOPILOT_INVALID, not a ground station) and, if configured, has the expected system id.
On an unsigned link (where anyone can forge a HEARTBEAT of system 1) it is chosen once it sent
``heartbeats`` HEARTBEATs within ``window_s`` wall seconds, and a candidate that also sends pose
(LOCAL_POSITION_NED, ATTITUDE_QUATERNION, ODOMETRY) wins over one that does not: a candidate
without pose is chosen only while no other candidate sends any. On a signed link every
accepted frame carries the link's key (the codec drops the rest), so the first signed
HEARTBEAT of an autopilot is the autopilot.
"""

from __future__ import annotations

import collections

__all__ = ["Discovery"]

_MAV_AUTOPILOT_INVALID, _MAV_TYPE_GCS = 8, 6


class Discovery:
    """Feed ``heartbeat(src, msg, now)`` and ``pose(src)``; the first returns the chosen src."""

    def __init__(self, *, heartbeats: int = 3, window_s: float = 3.0, signed: bool = False,
                 target_system: int = 0) -> None:
        self.heartbeats = 1 if signed else max(1, int(heartbeats))
        self.window_s = float(window_s)
        self.signed = signed
        self.target_system = int(target_system)
        self._seen: dict[tuple[int, int], collections.deque] = {}
        self._pose_senders: set[tuple[int, int]] = set()

    def pose(self, src: tuple[int, int]) -> None:
        self._pose_senders.add(src)

    def heartbeat(self, src: tuple[int, int], msg, now: float) -> tuple[int, int] | None:
        if msg.autopilot == _MAV_AUTOPILOT_INVALID or msg.type == _MAV_TYPE_GCS:
            return None
        if self.target_system and src[0] != self.target_system:
            return None
        times = self._seen.setdefault(src, collections.deque(maxlen=self.heartbeats))
        times.append(now)
        if len(times) < self.heartbeats or now - times[0] > self.window_s:
            return None
        if (not self.signed and src not in self._pose_senders
                and any(s != src for s in self._pose_senders if s in self._seen)):
            return None  # another candidate also streams pose: prefer it
        return src
