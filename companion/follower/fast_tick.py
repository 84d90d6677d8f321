"""``FastTick``: the ``Follower`` tick restructured for a cheap computer (issue 13; thesis
§3.3.2–3.3.4, the same equations as ``reference_tick``).

What differs from the reference composition, nothing else:

* The spline (eq. 3.12–3.14) is evaluated from the current segment's coefficients in the power
  basis (``StreamingBSpline.segment_coefficients``, computed once per segment and kept as
  floats): position and three derivatives in one Horner pass, the same arithmetic as
  ``StreamingBSpline.evaluate``, with no ``SplinePoint`` between the parts.
* The target's advance (eq. 3.27–3.31), its reference and its look-ahead (``preview``) share
  those coefficients; the speed profile (eq. 3.31, ``speed_profile``) and the braking check
  (``BrakingEnvelope.limit_cached``: the segment's part gathered once per segment) are
  written out on floats once per evaluation point, the sigmoid's constant term (eq. 3.28)
  once per follower.
* The attitude conversion (eq. 3.40–3.46) skips the checks of constants validated when the
  follower was built.

The cases it does not restructure go to ``reference_tick`` before anything is changed: the
thesis law, a path of fewer than four control points, the first tick after ``reset``, a
``gamma`` step refined on the chord, the target reaching the end of the path, a vanishing
``||p_d'||``. Every operation is the reference's in the same order: the outputs are the same
floats (tested).
"""

from __future__ import annotations

import math

from companion.follower.attitude import GRAVITY, quaternion_from_euler
from companion.follower.bspline import SplinePoint
from companion.follower.command import FollowerCommand, tick_inputs
from companion.follower.handover import command_effect
from companion.follower.reference_tick import advance_models, reference_tick
from companion.follower.speed_profile import LATERAL_SHARPNESS, TINY
from companion.follower.virtual_target import _LARGE_STEP, TargetState

__all__ = ["FastTick"]

_LAT_EXP = -0.5 / LATERAL_SHARPNESS
_G = GRAVITY  # the default g of acceleration_to_attitude


class FastTick:
    """``tick(dt, position, velocity, accel)`` of one ``Follower``; call it as a function."""

    def __init__(self, follower) -> None:
        f = follower
        self.f = f
        t = f.target
        self._k_sigma = 1.0 / (1.0 + math.exp(-t.sigmoid_c))  # eq. 3.28's constant term
        self._coef = f.spline._coef  # StreamingBSpline.segment_coefficients' cache
        self._xs = f.spline._xs  # its control points' x (the list is kept across clear())
        # The target's constants (VirtualTarget takes them once, when it is built).
        self._v_des, self._kg, self._alat = t.v_des, t.curvature_gain, t.max_lateral_acceleration
        self._env, self._brake = t._envelope, t.braking_deceleration
        self._start_acc, self._max_rate = t.start_acceleration, t.max_speed_rate
        cfg = f.config
        self._thrust_min, self._thrust_max = cfg.thrust_min, cfg.thrust_max
        self._tan_tilt, self._cos_tilt = math.tan(f._max_tilt), math.cos(f._max_tilt)
        if not (0.0 < f._max_tilt < 0.5 * math.pi):
            raise ValueError(f"max_tilt: must be in (0, pi/2) rad, got {f._max_tilt!r}")
        if not 0.0 <= cfg.thrust_min < cfg.thrust_max <= 1.0:
            raise ValueError(
                f"thrust limits: need 0 <= min < max <= 1, got {cfg.thrust_min}, {cfg.thrust_max}"
            )

    # -- the spline ----------------------------------------------------------------------------
    def _eval(self, gamma: float):
        """``(px, py, pz, d1x, d1y, d1z, d2x, d2y, d2z, d3x, d3y, d3z)`` at ``gamma`` (within
        ``[0, gamma_max]``, four control points or more)."""
        n = len(self._xs)
        g = min(max(gamma, 0.0), float(n - 3))
        i = min(int(g), n - 4)
        t = g - i
        c = self._coef.get(i)
        if c is None:
            c = self.f.spline.segment_coefficients(i)
        (a0, a1, a2, a3, a4, a5, a6, b0, b1, b2, b3, b4, b5, b6,
         e0, e1, e2, e3, e4, e5, e6) = c
        return (
            ((a3 * t + a2) * t + a1) * t + a0,
            ((b3 * t + b2) * t + b1) * t + b0,
            ((e3 * t + e2) * t + e1) * t + e0,
            (a6 * t + a4) * t + a1,
            (b6 * t + b4) * t + b1,
            (e6 * t + e4) * t + e1,
            a5 * t + a4,
            b5 * t + b4,
            e5 * t + e4,
            a5, b5, e5,
        )

    # -- the target ----------------------------------------------------------------------------
    def _profile(self, gamma, ev, dt):
        """``VirtualTarget._profile`` (eq. 3.31 with ``speed_profile``'s limits and the braking
        envelope) on floats; None where ``||p_d'||`` vanishes (the reference handles it)."""
        v_des = self._v_des
        ax, ay, az, bx, by, bz, ex, ey, ez = ev[3:]
        q = math.sqrt(ax * ax + ay * ay + az * az)
        if q < TINY:
            return None
        dq = (ax * bx + ay * by + az * bz) / q
        log_rate = -dq / q
        scale = 1.0
        kg = self._kg
        if kg > 0.0:
            w = math.sqrt(bx * bx + by * by + bz * bz)
            dw = (bx * ex + by * ey + bz * ez) / w if w > TINY else 0.0
            scale /= 1.0 + kg * w
            log_rate -= kg * dw / (1.0 + kg * w)
        alat = self._alat
        if alat > 0.0:
            cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
            cn = math.sqrt(cx * cx + cy * cy + cz * cz)
            q3 = q * q * q
            kappa = cn / q3
            if cn > TINY:
                dcn = (
                    cx * (ay * ez - az * ey) + cy * (az * ex - ax * ez) + cz * (ax * ey - ay * ex)
                ) / cn
            else:
                dcn = 0.0
            dkappa = dcn / q3 - 3.0 * cn * dq / (q3 * q)
            k = v_des * v_des / alat
            x = min(k * kappa, 1e12)
            x3 = x * x * x
            xn = x3 * x
            scale *= (1.0 + xn) ** _LAT_EXP
            log_rate -= 0.5 * x3 / (1.0 + xn) * k * dkappa
        v_d = v_des * scale / q
        dv_d = v_d * log_rate
        env = self._env
        if env is not None and q > TINY:
            lim_c = env.limit_cached(gamma)
            if lim_c < v_d * q:
                a = self._brake
                h = 0.5 * a * dt
                limit = math.sqrt(lim_c * lim_c + h * h) - h
                dq = (ax * bx + ay * by + az * bz) / q
                if limit + h > TINY:
                    dv_d = -a / (limit + h) - limit * dq / (q * q)
                else:
                    dv_d = 0.0
                v_d = limit / q
        return v_d, dv_d, q

    def _rates(self, ev, v_d, dv_d, q, sig, speed_cap, dt_cap, speed_floor):
        """``VirtualTarget._rates`` on floats: ``(gamma_dot, gamma_ddot, arc speed)``."""
        gd = sig * v_d
        speed = gd * q if q > TINY else sig * self._v_des
        rate = 0.0
        limited = False
        if speed_cap is not None and speed > speed_cap:
            speed, rate, limited = speed_cap, self._start_acc, True
        elif speed_floor is not None and speed < speed_floor:
            speed, rate, limited = speed_floor, -self._max_rate, True
        if limited:
            gd = speed / max(q, TINY)
        if dt_cap is not None and gd > dt_cap:
            gd = dt_cap
        if limited and q > TINY:
            d12 = ev[3] * ev[6] + ev[4] * ev[7] + ev[5] * ev[8]
            gdd = rate / q - gd * gd * d12 / (q * q)
        else:
            gdd = sig * dv_d * gd
        return gd, gdd, speed

    # -- the tick ------------------------------------------------------------------------------
    def __call__(self, dt, position_ned, velocity_ned, accel_ned=None) -> FollowerCommand:
        f = self.f
        dt, p, v, a_meas = tick_inputs(dt, position_ned, velocity_ned, accel_ned)
        prev = f._prev_target
        spline, tg = f.spline, f.target
        n = len(spline._xs)
        if not f.compensated or n < 4 or prev is None:
            return reference_tick(f, dt, p, v, a_meas)
        # Eq. 3.26-3.30: the target's step, computed before anything changes.
        err_prev = math.sqrt(
            (p[0] - prev[0]) ** 2 + (p[1] - prev[1]) ** 2 + (p[2] - prev[2]) ** 2
        )
        gmax = float(n - 3)
        gamma0 = tg.gamma
        step = min(dt * tg.gamma_dot, tg.max_gamma_step, gmax - gamma0)
        if step > _LARGE_STEP:
            return reference_tick(f, dt, p, v, a_meas)
        gamma = min(gamma0 + step, gmax)
        if gamma >= gmax:
            return reference_tick(f, dt, p, v, a_meas)
        ev = self._eval(gamma)
        prof = self._profile(gamma, ev, dt)
        if prof is None or prof[2] <= TINY:
            return reference_tick(f, dt, p, v, a_meas)
        v_d, dv_d, q = prof
        x = err_prev * err_prev - tg.sigmoid_c
        sig = 1.0 + (0.0 if x > 700.0 else 1.0 / (1.0 + math.exp(x))) - self._k_sigma
        speed0 = tg._speed
        cap = speed0 + self._start_acc * dt if self._start_acc > 0.0 else None
        floor = speed0 - self._max_rate * dt if self._env is not None else None
        dt_cap = tg.max_gamma_step / dt if dt > 0.0 else None
        gd, gdd, speed = self._rates(ev, v_d, dv_d, q, sig, cap, dt_cap, floor)
        # From here on, the reference's order of updates.
        ho = f._handover
        if ho is not None and not ho.started:
            f._seed_hover_from(ho.hover_seed(v))
        model, before = advance_models(f, dt, v)
        pd = (ev[0], ev[1], ev[2])
        d1 = (ev[3], ev[4], ev[5])
        d2 = (ev[6], ev[7], ev[8])
        tg.gamma, tg.gamma_dot, tg._speed, tg._sigma = gamma, gd, speed, sig
        tg.state = TargetState(
            gamma, SplinePoint(pd, d1, d2, (ev[9], ev[10], ev[11])), v_d, dv_d, gd, gdd, sig,
            False, speed,
        )
        if f.drag is not None:  # the blend sends the autopilot's command: no bias learnt from it
            f.drag.learn_bias = f._handover is None
        f.feed.update(dt, v, a_meas, before, model.state)
        # The reference now (VirtualTarget.reference) and at the look-ahead (preview).
        gd2 = gd * gd
        r0v = (d1[0] * gd, d1[1] * gd, d1[2] * gd)
        a0 = (d2[0] * gd2 + d1[0] * gdd, d2[1] * gd2 + d1[1] * gdd, d2[2] * gd2 + d1[2] * gdd)
        horizon = f._delay + 0.5 * dt
        p_hat, v_hat, a_hat = model.predict(p, v, horizon)
        tau_d = f._tau_d
        lead = horizon + tau_d
        if lead <= 0.0:
            vl, al = r0v, a0
        else:
            g = gamma + lead * (gd + 0.5 * lead * gdd)
            g = min(max(g, gamma), gmax, gamma + tg.max_gamma_step)
            el = self._eval(g)
            if g >= gmax:
                lgd = lgdd = 0.0
            else:
                pl = self._profile(g, el, 0.0)
                if pl is None:  # ||p_d'|| vanishes there: the reference's preview
                    ref_l = tg.preview(lead)
                    vl, al = ref_l.velocity, ref_l.acceleration
                    el = None
                else:
                    lcap = speed + self._start_acc * lead if self._start_acc > 0.0 else None
                    lfloor = speed - self._max_rate * lead if self._env is not None else None
                    lgd, lgdd, _ = self._rates(el, pl[0], pl[1], pl[2], sig, lcap, None, lfloor)
            if el is not None:
                lg2 = lgd * lgd
                vl = (el[3] * lgd, el[4] * lgd, el[5] * lgd)
                al = (
                    el[6] * lg2 + el[3] * lgdd,
                    el[7] * lg2 + el[4] * lgdd,
                    el[8] * lg2 + el[5] * lgdd,
                )
        # The reference at t + horizon: third-order Taylor (as reference_tick).
        il = 1.0 / lead if lead > 0.0 else 0.0
        j0, j1, j2 = (al[0] - a0[0]) * il, (al[1] - a0[1]) * il, (al[2] - a0[2]) * il
        h1, h2 = horizon, 0.5 * horizon * horizon
        h3 = h2 * horizon / 3.0
        rp0 = pd[0] + r0v[0] * h1 + a0[0] * h2 + j0 * h3
        rp1 = pd[1] + r0v[1] * h1 + a0[1] * h2 + j1 * h3
        rp2 = pd[2] + r0v[2] * h1 + a0[2] * h2 + j2 * h3
        rv0 = r0v[0] + a0[0] * h1 + j0 * h2
        rv1 = r0v[1] + a0[1] * h1 + j1 * h2
        rv2 = r0v[2] + a0[2] * h1 + j2 * h2
        ah0, ah1, ah2 = a0[0] + j0 * h1, a0[1] + j1 * h1, a0[2] + j2 * h1
        w = f._tau_t / tau_d if tau_d > 0.0 else 0.0
        kd = f.drag.k if f.drag is not None else 0.0
        bn, be = f.drag.bias if f.drag is not None else (0.0, 0.0)  # the wind's drag
        ff = (al[0] + kd * vl[0] - bn, al[1] + kd * vl[1] - be, ah2 + w * (al[2] - ah2))
        e_p = (p_hat[0] - rp0, p_hat[1] - rp1, p_hat[2] - rp2)
        e_v = (v_hat[0] - rv0, v_hat[1] - rv1, v_hat[2] - rv2)
        e_a = (
            a_hat[0] - kd * v_hat[0] + bn - ah0,
            a_hat[1] - kd * v_hat[1] + be - ah1,
            a_hat[2] - ah2,
        )
        u = f.law.control(e_p, e_v, ff, dt, e_a)
        hover = f.hover_thrust
        yaw = f._yaw if f.yaw_planner is None else f.yaw_planner.update(dt, r0v[:2], p[:2], f.yaw_peak)
        roll, pitch, quat, thrust, acc = self._attitude(u, yaw, f.mass, hover)
        tv = thrust * math.cos(roll) * math.cos(pitch)
        if f._handover is not None:
            quat, thrust = f._handover.apply(dt, quat, thrust)
            if f._handover.done:
                f._handover = None
            else:
                acc, tv = command_effect(quat, thrust, hover)
        model.push((acc[0], acc[1], acc[2], tv))
        if f.adaptation is not None:
            f.adaptation.command(f._t, acc)
        f._prev_target = pd
        err = math.sqrt((p[0] - pd[0]) ** 2 + (p[1] - pd[1]) ** 2 + (p[2] - pd[2]) ** 2)
        return FollowerCommand(
            quat, thrust, roll, pitch, yaw, u, pd, r0v, err, gamma, gmax, False, hover,
            f.law.saturated,
        )

    def _attitude(self, u, yaw, mass, hover_thrust):
        """Eq. 3.40–3.46 as ``acceleration_to_attitude`` (its constant checks done once):
        ``(roll, pitch, quaternion, thrust, acceleration)``."""
        ux, uy, uz = u
        if not (math.isfinite(yaw) and math.isfinite(hover_thrust)):
            raise ValueError(f"yaw/mass/hover_thrust: not finite: {(yaw, mass, hover_thrust)!r}")
        if not 0.0 < hover_thrust < 1.0:
            raise ValueError(f"hover_thrust: must be in (0, 1), got {hover_thrust!r}")
        g = _G
        cy, sy = math.cos(yaw), math.sin(yaw)
        fx, fy, fz = -mass * ux, -mass * uy, -mass * (uz - g)
        u1 = cy * fx + sy * fy
        u2 = -sy * fx + cy * fy
        u3 = fz
        z_per_thrust = mass * g / hover_thrust
        u3_min = self._thrust_min * z_per_thrust * self._cos_tilt
        if u3 < u3_min:
            u3 = u3_min
        horiz = math.hypot(u1, u2)
        horiz_max = u3 * self._tan_tilt
        if horiz > horiz_max:
            k = horiz_max / horiz
            u1 *= k
            u2 *= k
        n2 = u1 * u1 + u2 * u2 + u3 * u3
        zn = math.sqrt(n2)
        thrust = hover_thrust * zn / (mass * g)
        tmin, tmax = self._thrust_min, self._thrust_max
        if thrust > tmax or thrust < tmin:
            thrust = min(max(thrust, tmin), tmax)
            zn = thrust * z_per_thrust
        roll = math.asin(max(-1.0, min(1.0, -u2 / math.sqrt(n2))))
        pitch = math.atan2(u1, u3)
        q = quaternion_from_euler(roll, pitch, yaw)
        inv_n = 1.0 / math.sqrt(n2)
        a = zn / mass
        acc = (-a * ((u1 * cy - u2 * sy) * inv_n), -a * ((u1 * sy + u2 * cy) * inv_n),
               -a * (u3 * inv_n) + g)
        return roll, pitch, q, thrust, acc
