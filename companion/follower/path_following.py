"""PID path-following law with feed-forward (thesis §3.3.3, eq. 3.32–3.36; SPEC §7).

Eq. 3.36: ``u_des = h(gamma) v_d(gamma) - Kp e_p - Kv e_v - Ki ∫e_p``, saturated to
``||u_des|| <= a_max`` (3 m/s^2) with anti-windup on the integral.

Our extension (SPEC §7 leaves the inner loop out of the law): when the inner loop realizes the
commanded acceleration through a first-order lag ``tau`` (per axis), the command

    u = a_des + tau * d(a_des)/dt,   a_des = a_ref - Kp e_p - Kv e_v - Ki ∫e_p

makes the realized acceleration converge to ``a_des`` with time constant ``tau``, so the
closed loop keeps the poles the thesis gains were tuned for instead of losing damping. Expanded:

    u = ff - (Kp + tau Ki) e_p - (Kv + tau Kp) e_v - tau Kv e_a - Ki ∫e_p

with ``ff = a_ref + tau j_ref`` (the caller passes it, from a look-ahead of the reference) and
``e_a`` the error of the realized acceleration. ``tau = 0`` is exactly eq. 3.36.

Second extension (``approach_speed > 0``, ours): the PD part is written
``-Kv (e_v + (Kp/Kv) e_p)`` and the "position term" ``(Kp/Kv) e_p`` (a velocity) is limited in
norm to ``approach_speed``. Near the path nothing changes; far from it the vehicle closes in at
a bounded relative speed instead of building up the speed that makes the saturated PD
overshoot the target. The integral only runs inside that linear region.
"""

from __future__ import annotations

import math

__all__ = ["PathFollower", "position_velocity_errors"]


def position_velocity_errors(position, velocity, target_position, target_velocity):
    """Eq. 3.32–3.33: ``e_p = p - p_d(gamma)``, ``e_v = p' - p_d'(gamma) v_d(gamma)``."""
    e_p = tuple(float(position[k]) - target_position[k] for k in range(3))
    e_v = tuple(float(velocity[k]) - target_velocity[k] for k in range(3))
    return e_p, e_v


def _triple(name: str, v) -> tuple[float, float, float]:
    try:
        a, b, c = (float(x) for x in v)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected 3 numbers, got {v!r}") from exc
    if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
        raise ValueError(f"{name}: not finite: {(a, b, c)!r}")
    return (a, b, c)


class PathFollower:
    """Eq. 3.36 with per-axis gains (thesis values by default), saturation and anti-windup.

    ``control(e_p, e_v, feedforward, dt)`` returns ``u_des`` (NED, m/s^2) as a 3-tuple.
    Anti-windup is conditional integration: the integral does not grow while the output is
    saturated and growing it would push further into the saturation; it is also clamped to
    ``integral_limit`` (m s) per axis. ``reset()`` clears the integral (takeoff, failsafe).
    """

    def __init__(
        self,
        kp=(5.5, 5.5, 4.5),
        ki=(0.5, 0.5, 0.75),
        kv=(2.0, 2.0, 1.0),
        max_acceleration: float = 3.0,
        integral_limit: float = 2.0,
        lag=(0.0, 0.0, 0.0),
        approach_speed: float = 0.0,
    ) -> None:
        self.kp = _triple("kp", kp)
        self.ki = _triple("ki", ki)
        self.kv = _triple("kv", kv)
        self.lag = _triple("lag", lag)
        for name, v in (("kp", self.kp), ("ki", self.ki), ("kv", self.kv), ("lag", self.lag)):
            if min(v) < 0.0:
                raise ValueError(f"{name}: gains must be >= 0, got {v!r}")
        if not (math.isfinite(max_acceleration) and max_acceleration > 0.0):
            raise ValueError(f"max_acceleration: must be > 0, got {max_acceleration!r}")
        if not (math.isfinite(integral_limit) and integral_limit >= 0.0):
            raise ValueError(f"integral_limit: must be >= 0, got {integral_limit!r}")
        if not (math.isfinite(approach_speed) and approach_speed >= 0.0):
            raise ValueError(f"approach_speed: must be >= 0, got {approach_speed!r}")
        if approach_speed > 0.0 and min(self.kv) <= 0.0:
            raise ValueError("approach_speed needs kv > 0 on every axis")
        self.approach_speed = float(approach_speed)
        self.max_acceleration = float(max_acceleration)
        self.integral_limit = float(integral_limit)
        self._set_effective_gains()
        self.reset()

    def _set_effective_gains(self) -> None:
        kp, ki, kv, tau = self.kp, self.ki, self.kv, self.lag
        self._gp = tuple(kp[k] + tau[k] * ki[k] for k in range(3))
        self._gv = tuple(kv[k] + tau[k] * kp[k] for k in range(3))
        self._ga = tuple(tau[k] * kv[k] for k in range(3))

    def set_lag(self, lag) -> None:
        """Change the inner-loop time constants the law compensates (0 = eq. 3.36)."""
        self.lag = _triple("lag", lag)
        self._set_effective_gains()

    def reset(self) -> None:
        """Clear the integral of the position error."""
        self.integral = [0.0, 0.0, 0.0]
        self.saturated = False
        self.approach_limited = False

    def control(self, e_p, e_v, feedforward, dt: float, e_a=None) -> tuple[float, float, float]:
        """Eq. 3.36: ``u = ff - Kp e_p - Kv e_v - Ki ∫e_p``, saturated; lag terms if set.

        ``e_p``, ``e_v``, ``feedforward`` (and ``e_a``, the realized-acceleration error, used
        only with a nonzero ``lag``) are 3-sequences of floats; ``dt`` the tick in seconds.
        """
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt: expected a finite number >= 0, got {dt!r}")
        # Written out per axis (hot path, issue 13); the same operations as the loop form.
        gp0, gp1, gp2 = self._gp
        gv0, gv1, gv2 = self._gv
        ki0, ki1, ki2 = self.ki
        integ = self.integral
        p0, p1, p2 = e_p
        v0, v1, v2 = e_v
        scale = 1.0
        if self.approach_speed > 0.0:
            kp, kv = self.kp, self.kv
            r0, r1, r2 = kp[0] / kv[0] * p0, kp[1] / kv[1] * p1, kp[2] / kv[2] * p2
            rn = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
            if rn > self.approach_speed:
                scale = self.approach_speed / rn
        u0 = feedforward[0] - scale * gp0 * p0 - gv0 * v0 - ki0 * integ[0]
        u1 = feedforward[1] - scale * gp1 * p1 - gv1 * v1 - ki1 * integ[1]
        u2 = feedforward[2] - scale * gp2 * p2 - gv2 * v2 - ki2 * integ[2]
        if e_a is not None:
            ga = self._ga
            u0 -= ga[0] * e_a[0]
            u1 -= ga[1] * e_a[1]
            u2 -= ga[2] * e_a[2]
        if scale < 1.0:  # the lag term of the (limited) position part
            lag, kp = self.lag, self.kp
            u0 += (1.0 - scale) * lag[0] * kp[0] * v0
            u1 += (1.0 - scale) * lag[1] * kp[1] * v1
            u2 += (1.0 - scale) * lag[2] * kp[2] * v2
        n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        if not math.isfinite(n):
            raise ValueError(f"path following: non-finite acceleration from e_p={e_p!r}")
        amax = self.max_acceleration
        saturated = n > amax
        if saturated:
            s = amax / n
            u0, u1, u2 = u0 * s, u1 * s, u2 * s
        self.saturated = saturated
        # Conditional integration (anti-windup): skip an axis whose integral term would push
        # the unsaturated command further out (its -Ki*de has the sign of u).
        self.approach_limited = scale < 1.0
        if scale < 1.0:
            return (u0, u1, u2)
        lim = self.integral_limit
        de = p0 * dt
        if not (saturated and ki0 > 0.0 and (-de) * u0 > 0.0):
            integ[0] = min(max(integ[0] + de, -lim), lim)
        de = p1 * dt
        if not (saturated and ki1 > 0.0 and (-de) * u1 > 0.0):
            integ[1] = min(max(integ[1] + de, -lim), lim)
        de = p2 * dt
        if not (saturated and ki2 > 0.0 and (-de) * u2 > 0.0):
            integ[2] = min(max(integ[2] + de, -lim), lim)
        return (u0, u1, u2)
