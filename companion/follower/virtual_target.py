"""Virtual target moving along the B-spline path (thesis §3.3.2–3.3.3; SPEC §6–7).

``gamma`` is the path parameter; the target sits at ``p_d(gamma)``. Each tick::

    gamma <- min(gamma + dt * gamma_dot, gamma_max)          (eq. 3.29, erratum of 3.30)
    gamma_dot = sigma(e_p) * v_d(gamma)                        (eq. 3.27, 3.37)

with the speed profile of eq. 3.31 and the sigmoid slow-down of eq. 3.28. SPEC §7 choice: the
step of ``gamma`` is capped (default: one segment per tick) so a repeated waypoint
(``||p_d'|| -> 0``) cannot make the target jump.

Optional, off in the thesis law (each one a ``FollowerConfig`` field, 0 disables it):

* ``max_lateral_acceleration``: the arc speed is softly limited to ``sqrt(a_lat / kappa)`` with
  ``s = V / (1 + (V^2 kappa / a_lat)^2)^(1/4)``, so tight curves (the 1 m circle at 2 m/s) are
  flown within the acceleration budget instead of saturating it.
* ``start_acceleration``: the target's arc speed rises at most this fast (m/s^2), so it does not
  leave a vehicle at rest with a velocity step of ``V_des``.
* ``braking_deceleration``: the target brakes to stop on ``gamma_max`` instead of stopping dead,
  and brakes ahead of every point whose profile speed is lower (a tight turn, a cusp from a
  repeated waypoint, a reversal), at this deceleration (m/s^2): ``BrakingEnvelope``. With it on,
  the target's arc speed also never changes by more than ``max_speed_rate * dt`` per tick
  (``max(start_acceleration, 1.15 braking_deceleration)``).

Everything is plain float arithmetic (no numpy) to keep a tick cheap.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from companion.follower.braking import BrakingEnvelope
from companion.follower.bspline import SplinePoint, StreamingBSpline
from companion.follower.speed_profile import TINY, speed_profile

__all__ = ["sigma", "speed_profile", "VirtualTarget", "TargetState", "Reference"]


def sigma(error_norm: float, c: float = 2.0) -> float:
    """Eq. 3.28: ``1 + 1/(1 + exp(||e||^2 - c)) - 1/(1 + exp(-c))``, in (0, 1], 1 at e = 0."""
    x = error_norm * error_norm - c
    if x > 700.0:  # exp overflow; the middle term is 0 there
        mid = 0.0
    else:
        mid = 1.0 / (1.0 + math.exp(x))
    return 1.0 + mid - 1.0 / (1.0 + math.exp(-c))


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


_TINY = TINY
_LARGE_STEP = 0.05  # gamma steps above this are refined on the chord length


class Reference(NamedTuple):
    """Where the target is (or will be): position, velocity, acceleration (NED, m, s)."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    acceleration: tuple[float, float, float]
    gamma: float


class TargetState(NamedTuple):
    """The target after ``VirtualTarget.advance``: path point and progression."""

    gamma: float
    point: SplinePoint  # p_d and its derivatives at gamma
    v_d: float  # eq. 3.31 at gamma (after the optional limits)
    dv_d: float  # dv_d/dgamma
    gamma_dot: float  # the target's actual rate (sigma, ramp and end limits applied)
    gamma_ddot: float  # its time derivative (sigma held constant)
    sigma: float
    waiting_at_end: bool
    speed: float  # the target's arc speed, m/s

    @property
    def h(self) -> tuple[float, float, float]:
        """Eq. 3.35: ``h(gamma) = p_d'' v_d + p_d' dv_d/dgamma``."""
        d1, d2 = self.point.d1, self.point.d2
        return tuple(d2[k] * self.v_d + d1[k] * self.dv_d for k in range(3))  # type: ignore


class VirtualTarget:
    """The virtual target of §3.3.3 on a ``StreamingBSpline``.

    Call ``advance(dt, error_norm)`` once per control tick with the distance between the
    vehicle and the target of the previous tick (eq. 3.26); read the result from the returned
    ``TargetState``. ``preview(horizon)`` predicts the reference a short time ahead (used by
    the lag-compensated law). ``waiting_at_end`` is true while ``gamma == gamma_max``.
    """

    def __init__(
        self,
        spline: StreamingBSpline,
        v_des: float = 0.7,
        sigmoid_c: float = 2.0,
        curvature_gain: float = 0.0,
        max_lateral_acceleration: float = 0.0,
        start_acceleration: float = 0.0,
        braking_deceleration: float = 0.0,
        max_gamma_step: float = 1.0,
    ) -> None:
        for name, v in (
            ("v_des", v_des),
            ("sigmoid_c", sigmoid_c),
            ("curvature_gain", curvature_gain),
            ("max_lateral_acceleration", max_lateral_acceleration),
            ("start_acceleration", start_acceleration),
            ("braking_deceleration", braking_deceleration),
            ("max_gamma_step", max_gamma_step),
        ):
            if not math.isfinite(v) or v < 0.0:
                raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")
        if max_gamma_step <= 0.0:
            raise ValueError("max_gamma_step: must be > 0")
        self.spline = spline
        self.v_des = v_des
        self.sigmoid_c = sigmoid_c
        self.curvature_gain = curvature_gain
        self.max_lateral_acceleration = max_lateral_acceleration
        self.start_acceleration = start_acceleration
        self.braking_deceleration = braking_deceleration
        self.max_gamma_step = max_gamma_step
        # The target's speed changes by at most this per second (with braking on; ours): the
        # ramp's rate, and a margin over the braking deceleration so its envelope is followed.
        self.max_speed_rate = max(start_acceleration, 1.15 * braking_deceleration)
        self._envelope = None
        if braking_deceleration > 0.0:
            self._envelope = BrakingEnvelope(
                spline, v_des, braking_deceleration, curvature_gain, max_lateral_acceleration
            )
        self.reset()

    def reset(self, gamma: float = 0.0) -> None:
        """Put the target at ``gamma`` (default the start of the path), at rest."""
        self.gamma = float(gamma)
        self.gamma_dot = 0.0
        self._speed = 0.0  # arc speed of the last tick, m/s
        self._sigma = 1.0
        if self.braking_deceleration > 0.0:
            self._envelope.reset()
        self.state: TargetState | None = None

    # -- profile with the optional limits -------------------------------------------------------
    def _profile(self, gamma: float, pt: SplinePoint, dt: float = 0.0) -> tuple[float, float, float]:
        v_d, dv_d, q = speed_profile(
            pt, self.v_des, self.curvature_gain, self.max_lateral_acceleration
        )
        if self._envelope is not None and q > _TINY:
            lim_c = self._envelope.limit(gamma)
            if lim_c < v_d * q:
                # Discrete-time braking (ours): v = sqrt(L^2 + h^2) - h, h = a dt / 2, so
                # Euler steps of dt reach a stop point with a last speed of at most a dt.
                a = self.braking_deceleration
                h = 0.5 * a * dt
                limit = math.sqrt(lim_c * lim_c + h * h) - h
                dq = _dot(pt.d1, pt.d2) / q
                # d/dgamma of limit/q, with d(L^2)/dgamma = -2 a ||p'||.
                if limit + h > _TINY:
                    dv_d = -a / (limit + h) - limit * dq / (q * q)
                else:
                    dv_d = 0.0
                v_d = limit / q
        return v_d, dv_d, q

    def _rates(self, pt, v_d, dv_d, q, sig, speed_cap, dt_cap, speed_floor=None):
        """gamma_dot, gamma_ddot and the arc speed (m/s) at one point, given the ramp's cap and
        the floor of the speed-rate limit."""
        gd = sig * v_d
        speed = gd * q if q > _TINY else sig * self.v_des
        rate = 0.0  # the arc acceleration imposed by a limit, if one binds
        limited = False
        if speed_cap is not None and speed > speed_cap:
            speed, rate, limited = speed_cap, self.start_acceleration, True
        elif speed_floor is not None and speed < speed_floor:
            speed, rate, limited = speed_floor, -self.max_speed_rate, True
        if limited:
            gd = speed / max(q, _TINY)
        if dt_cap is not None and gd > dt_cap:
            gd = dt_cap
        if limited and q > _TINY:
            gdd = rate / q - gd * gd * _dot(pt.d1, pt.d2) / (q * q)
        else:
            gdd = sig * dv_d * gd
        return gd, gdd, speed

    # -- the tick -------------------------------------------------------------------------------
    def advance(self, dt: float, error_norm: float) -> TargetState:
        """Eq. 3.27–3.30: move ``gamma`` by ``dt`` and compute the new rate at the new point.

        ``error_norm`` is ``||p - p_d||`` against the previous target (eq. 3.26).
        """
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt: expected a finite number >= 0, got {dt!r}")
        if not (math.isfinite(error_norm) and error_norm >= 0.0):
            raise ValueError(f"error_norm: expected a finite number >= 0, got {error_norm!r}")
        gmax = self.spline.gamma_max
        step = min(dt * self.gamma_dot, self.max_gamma_step, gmax - self.gamma)
        if step > _LARGE_STEP:
            step = self._arc_step(step, self._speed * dt)
        self.gamma = min(self.gamma + step, gmax)  # SPEC §6 erratum: min, not max
        pt = self.spline.evaluate(self.gamma)
        v_d, dv_d, q = self._profile(self.gamma, pt, dt)
        sig = sigma(error_norm, self.sigmoid_c)
        self._sigma = sig
        waiting = self.gamma >= gmax
        if waiting:
            gd = gdd = 0.0
            v_d = dv_d = 0.0
        else:
            cap = None
            if self.start_acceleration > 0.0:
                cap = self._speed + self.start_acceleration * dt
            floor = None
            if self._envelope is not None:  # the speed never drops faster than the rate limit
                floor = self._speed - self.max_speed_rate * dt
            dt_cap = self.max_gamma_step / dt if dt > 0.0 else None
            gd, gdd, speed = self._rates(pt, v_d, dv_d, q, sig, cap, dt_cap, floor)
        self.gamma_dot = gd
        self._speed = 0.0 if waiting else speed
        self.state = TargetState(self.gamma, pt, v_d, dv_d, gd, gdd, sig, waiting, self._speed)
        return self.state

    def _arc_step(self, step: float, chord: float) -> float:
        """The ``gamma`` step whose chord is ``chord`` metres, at most ``step`` (bisection).

        Our refinement of the Euler step of eq. 3.29 where ``||p_d'||`` changes fast within a
        step (the start of the path, where ``||p_d'(0)|| = 0``; repeated waypoints): there
        ``dt * gamma_dot`` would overshoot the distance the target should travel.
        """
        c0 = self.spline.position(self.gamma)

        def chord_of(d: float) -> float:
            c = self.spline.position(self.gamma + d)
            return math.sqrt((c[0] - c0[0]) ** 2 + (c[1] - c0[1]) ** 2 + (c[2] - c0[2]) ** 2)

        if chord_of(step) <= chord:
            return step
        lo, hi = 0.0, step
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            if chord_of(mid) < chord:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    @property
    def waiting_at_end(self) -> bool:
        """True while the target sits on ``gamma_max`` waiting for more waypoints."""
        return self.gamma >= self.spline.gamma_max

    @property
    def remaining_segments(self) -> float:
        """``gamma_max - gamma``: how much path is left, in segments."""
        return max(self.spline.gamma_max - self.gamma, 0.0)

    def reference(self) -> Reference:
        """The target now: ``p_d``, ``p_d' gamma_dot`` and ``p_d'' gamma_dot^2 + p_d' gamma_ddot``."""
        s = self.state
        if s is None:
            raise ValueError("advance() the target first")
        d1, d2 = s.point.d1, s.point.d2
        gd, gdd = s.gamma_dot, s.gamma_ddot
        gd2 = gd * gd
        return Reference(
            s.point.position,
            (d1[0] * gd, d1[1] * gd, d1[2] * gd),
            (d2[0] * gd2 + d1[0] * gdd, d2[1] * gd2 + d1[1] * gdd, d2[2] * gd2 + d1[2] * gdd),
            s.gamma,
        )

    def preview(self, horizon: float) -> Reference:
        """The reference ``horizon`` seconds ahead, ``sigma`` held constant (our choice).

        ``gamma`` is extrapolated to second order, then the rates are those of the profile at
        the predicted point (the ramp's speed cap grows by ``start_acceleration * horizon``).
        """
        s = self.state
        if s is None:
            raise ValueError("advance() the target first")
        if horizon <= 0.0 or s.waiting_at_end:
            return self.reference()
        gmax = self.spline.gamma_max
        g = s.gamma + horizon * (s.gamma_dot + 0.5 * horizon * s.gamma_ddot)
        g = min(max(g, s.gamma), gmax, s.gamma + self.max_gamma_step)
        pt = self.spline.evaluate(g)
        if g >= gmax:
            gd = gdd = 0.0
        else:
            v_d, dv_d, q = self._profile(g, pt)
            cap = None
            if self.start_acceleration > 0.0:
                cap = self._speed + self.start_acceleration * horizon
            floor = None
            if self._envelope is not None:
                floor = self._speed - self.max_speed_rate * horizon
            gd, gdd, _ = self._rates(pt, v_d, dv_d, q, s.sigma, cap, None, floor)
        d1, d2 = pt.d1, pt.d2
        gd2 = gd * gd
        return Reference(
            pt.position,
            (d1[0] * gd, d1[1] * gd, d1[2] * gd),
            (d2[0] * gd2 + d1[0] * gdd, d2[1] * gd2 + d1[1] * gdd, d2[2] * gd2 + d1[2] * gdd),
            g,
        )
