"""The hand-over from the autopilot's own command to the follower's (issue 11 item 2; ours).

At the switch to OFFBOARD the first setpoints continue what the autopilot was commanding
(its attitude and thrust, read from ``ATTITUDE_TARGET``) and move linearly, over ``blend_s``
seconds of tick time, to the follower's command: quaternions by normalized linear
interpolation on the shorter arc, thrust linearly. Pure float arithmetic, time enters as ``dt``.
"""

from __future__ import annotations

import math

from companion.follower.attitude import GRAVITY

__all__ = ["HandoverBlend", "body_z", "command_effect"]


def body_z(q) -> tuple[float, float, float]:
    """Third column of the rotation matrix (body FRD -> NED) of the unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def command_effect(q, thrust: float, hover: float):
    """Eq. 3.38 with the hover estimate: the NED acceleration and vertical thrust that the
    command ``(q, thrust)`` produces, ``((a_n, a_e, a_d), thrust * body_z[2])``."""
    bx, by, bz = body_z(q)
    a = thrust / hover * GRAVITY
    return (-a * bx, -a * by, GRAVITY - a * bz), thrust * bz


def _unit_quaternion(name: str, q) -> tuple[float, float, float, float]:
    try:
        w, x, y, z = (float(v) for v in q)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected 4 numbers (w, x, y, z), got {q!r}") from exc
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not (math.isfinite(n) and n > 1e-6):
        raise ValueError(f"{name}: not a finite nonzero quaternion: {q!r}")
    return (w / n, x / n, y / n, z / n)


class HandoverBlend:
    """Blend weight 0 on the first command after the hand-over, 1 after ``blend_s`` seconds.

    ``apply(dt, q, thrust)`` returns the blended ``(quaternion, thrust)`` for this tick;
    ``done`` is true once the follower's command passes through unchanged.
    """

    def __init__(self, thrust: float, q_wxyz, blend_s: float = 1.0) -> None:
        thrust = float(thrust)
        if not (math.isfinite(thrust) and 0.0 <= thrust <= 1.0):
            raise ValueError(f"handover thrust: expected a normalized thrust in [0, 1], got {thrust!r}")
        blend_s = float(blend_s)
        if not (math.isfinite(blend_s) and blend_s >= 0.0):
            raise ValueError(f"handover blend_s: expected a finite number of seconds >= 0, got {blend_s!r}")
        self.thrust = thrust
        self.quaternion = _unit_quaternion("handover quaternion", q_wxyz)
        self.blend_s = blend_s
        self.elapsed = None  # None until the first command
        self.done = False

    @property
    def started(self) -> bool:
        """True once the first blended command has been computed."""
        return self.elapsed is not None

    def hover_seed(self, velocity_ned, max_speed: float = 0.3) -> float | None:
        """The vertical part of the autopilot's thrust if the vehicle hovers (speed at most
        ``max_speed`` m/s): its hover thrust; else None."""
        v = velocity_ned
        tv = self.thrust * body_z(self.quaternion)[2]
        if math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) <= max_speed and tv > 0.0:
            return tv
        return None

    def weight(self, dt: float) -> float:
        """Advance by ``dt`` (ignored on the first command) and return the follower's weight."""
        self.elapsed = 0.0 if self.elapsed is None else self.elapsed + dt
        if self.blend_s <= 0.0 or self.elapsed >= self.blend_s - 1e-9:
            self.done = True
            return 1.0
        return self.elapsed / self.blend_s

    def apply(self, dt: float, q, thrust: float):
        """The command to send this tick: the autopilot's, moved by the weight toward ``q, thrust``."""
        w = self.weight(dt)
        if w >= 1.0:
            return tuple(q), thrust
        a = self.quaternion
        dot = a[0] * q[0] + a[1] * q[1] + a[2] * q[2] + a[3] * q[3]
        s = 1.0 if dot >= 0.0 else -1.0  # the shorter arc
        m = [(1.0 - w) * a[k] + w * s * q[k] for k in range(4)]
        n = math.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2] + m[3] * m[3])
        if m[0] < 0.0:
            n = -n
        qb = (m[0] / n, m[1] / n, m[2] / n, m[3] / n)
        return qb, (1.0 - w) * self.thrust + w * thrust
