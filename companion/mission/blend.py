"""The hand-over blend: OFFBOARD starts where the autopilot's own controller was (SPEC §9).

Pure: time enters as an argument. From the autopilot's last attitude and thrust command
(ATTITUDE_TARGET) to the follower's, linearly in time over ``duration_s``: the thrust by linear
interpolation, the attitude by normalized linear interpolation of the quaternions (the shorter
way round), which for the small angles of a hover is the slerp to within 1e-4 rad.
"""

from __future__ import annotations

import math

__all__ = ["HandoverBlend"]


class HandoverBlend:
    """``apply(t, q, thrust)`` mixes the autopilot's command into the follower's until done."""

    def __init__(self, duration_s: float) -> None:
        if not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise ValueError(f"mission.handover_blend_s: must be >= 0, got {duration_s!r}")
        self.duration_s = float(duration_s)
        self._from: tuple[tuple[float, ...], float] | None = None
        self._t0: float | None = None
        self._released = False
        self.done = True

    def start(self, q_wxyz, thrust: float) -> None:
        """Send this command (the autopilot's last ATTITUDE_TARGET) until ``release()``, then
        blend from it to the follower's."""
        self._from = (tuple(float(c) for c in q_wxyz), float(thrust))
        self._t0 = None
        self._released = False
        self.done = False

    def release(self) -> None:
        """The autopilot follows our setpoints now: the blend starts at the next tick."""
        self._released = True
        if self.duration_s == 0.0:
            self.done = True

    def weight(self, t: float) -> float:
        """The follower's share at vehicle time ``t`` (0 until released, 1 when done)."""
        if self.done:
            return 1.0
        if not self._released:
            return 0.0
        if self._t0 is None:
            self._t0 = t
        w = (t - self._t0) / self.duration_s if self.duration_s > 0 else 1.0
        return min(max(w, 0.0), 1.0)

    def apply(self, t: float, q_wxyz, thrust: float) -> tuple[tuple[float, ...], float]:
        """The command to send at ``t`` given the follower's ``q_wxyz`` and ``thrust``."""
        if self.done or self._from is None:
            return tuple(q_wxyz), thrust
        w = self.weight(t)
        if w >= 1.0:
            self.done = True
            return tuple(q_wxyz), thrust
        q0, th0 = self._from
        q1 = tuple(float(c) for c in q_wxyz)
        if sum(a * b for a, b in zip(q0, q1)) < 0.0:
            q1 = tuple(-c for c in q1)
        q = [(1.0 - w) * a + w * b for a, b in zip(q0, q1)]
        n = math.sqrt(sum(c * c for c in q))
        return tuple(c / n for c in q), (1.0 - w) * th0 + w * float(thrust)
