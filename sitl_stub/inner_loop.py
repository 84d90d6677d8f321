"""PX4-like inner loop: quaternion attitude P -> rate PID -> normalized mixer; position control.

Frames: local NED (positions, velocities, world vectors) and body FRD (rates, torques);
quaternions Hamilton ``(w, x, y, z)`` rotating FRD into NED.  All arithmetic is on Python floats
on purpose: the rate loop runs once per physics step, and scalar float code costs a few
microseconds where small numpy arrays cost tens.

The structure mirrors PX4's modules, one class each, talking through setpoints:
``PositionController`` (mc_pos_control: position P -> velocity PID -> acceleration -> thrust
vector -> attitude + collective thrust), ``AttitudeController`` (mc_att_control
``AttitudeControl::update``: reduced/full attitude mix with MC_YAW_WEIGHT, error
``2 * imag(canonical(q^-1 qd))``, MC_*_P gains, MC_*RATE_MAX limits), ``RateController``
(mc_rate_control ``RateControl::update``: P, I with PX4's i-factor and limits, D on the 30 Hz
low-passed angular acceleration, integral frozen while landed) and ``Mixer`` (PX4 control
allocation normalization for quad-x: roll/pitch +-0.707 per motor, yaw +-1, thrust 1).
"""

from __future__ import annotations

import math

from mavwire.frames import euler_from_quat, quat_from_euler
from sitl_stub.config import ControlParams
from sitl_stub.model import ROTORS_FRD

__all__ = [
    "qmul",
    "qconj",
    "quat_from_euler",
    "euler_from_quat",
    "AttitudeController",
    "RateController",
    "Mixer",
    "PositionController",
]


def qmul(a, b):
    """Hamilton product a*b of (w, x, y, z) tuples."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def qconj(q):
    """Inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def _dcm_z(q):
    """Third column of the rotation matrix: body z axis expressed in NED."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def _quat_between(src, dst):
    """Shortest rotation taking unit vector src onto dst (PX4 ``Quatf(src, dst)``)."""
    cx = src[1] * dst[2] - src[2] * dst[1]
    cy = src[2] * dst[0] - src[0] * dst[2]
    cz = src[0] * dst[1] - src[1] * dst[0]
    dot = src[0] * dst[0] + src[1] * dst[1] + src[2] * dst[2]
    if cx * cx + cy * cy + cz * cz < 1e-12 and dot < 0.0:
        ax, ay, az = abs(src[0]), abs(src[1]), abs(src[2])
        if ax < ay:
            o = (1.0, 0.0, 0.0) if ax < az else (0.0, 0.0, 1.0)
        else:
            o = (0.0, 1.0, 0.0) if ay < az else (0.0, 0.0, 1.0)
        cx = src[1] * o[2] - src[2] * o[1]
        cy = src[2] * o[0] - src[0] * o[2]
        cz = src[0] * o[1] - src[1] * o[0]
        w = 0.0
    else:
        w = dot + 1.0
    n = math.sqrt(w * w + cx * cx + cy * cy + cz * cz)
    return (w / n, cx / n, cy / n, cz / n)


class AttitudeController:
    """PX4 ``AttitudeControl``: attitude setpoint (q_sp) -> body rate setpoint (rad/s, FRD)."""

    def __init__(self, p: ControlParams):
        # PX4 setProportionalGain: the yaw gain is divided by the yaw weight to compensate the
        # weighting of the yaw error in the reduced/full attitude mix.
        yaw_p = p.yaw_p / p.yaw_weight if p.yaw_weight > 1e-4 else p.yaw_p
        self.gain = (p.roll_p, p.pitch_p, yaw_p)
        self.rate_max = tuple(math.radians(v) for v in
                              (p.roll_rate_max_deg, p.pitch_rate_max_deg, p.yaw_rate_max_deg))
        self.yaw_w = p.yaw_weight

    def update(self, q, qd):
        """Rate setpoint for attitude q and setpoint qd (unit quaternions, FRD -> NED).

        Written out in scalars (it runs at 250 Hz, x100 real time); same algebra as
        ``update_reference``."""
        w, x, y, z = q
        dw, dx, dy, dz = qd
        # body z axes of q and qd in NED
        e0, e1, e2 = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
        f0, f1, f2 = 2.0 * (dx * dz + dw * dy), 2.0 * (dy * dz - dw * dx), 1.0 - 2.0 * (dx * dx + dy * dy)
        cx, cy, cz = e1 * f2 - e2 * f1, e2 * f0 - e0 * f2, e0 * f1 - e1 * f0
        dot = e0 * f0 + e1 * f1 + e2 * f2
        if cx * cx + cy * cy + cz * cz < 1e-12 and dot < 0.0:
            return self.update_reference(q, qd)
        rw = dot + 1.0
        n = math.sqrt(rw * rw + cx * cx + cy * cy + cz * cz)
        rw, rx, ry, rz = rw / n, cx / n, cy / n, cz / n
        if abs(rx) > 1.0 - 1e-5 or abs(ry) > 1.0 - 1e-5:
            rw, rx, ry, rz = dw, dx, dy, dz
        else:  # qr = qr * q
            rw, rx, ry, rz = (rw * w - rx * x - ry * y - rz * z, rw * x + rx * w + ry * z - rz * y,
                              rw * y - rx * z + ry * w + rz * x, rw * z + rx * y - ry * x + rz * w)
        # qm = conj(qr) * qd: only w and z are needed
        mw = rw * dw + rx * dx + ry * dy + rz * dz
        mz = rw * dz - rx * dy + ry * dx - rz * dw
        if mw < 0.0:
            mw, mz = -mw, -mz
        mw = 1.0 if mw > 1.0 else mw
        mz = -1.0 if mz < -1.0 else (1.0 if mz > 1.0 else mz)
        a = math.cos(self.yaw_w * math.acos(mw))
        b = math.sin(self.yaw_w * math.asin(mz))
        # qd = qr * (a, 0, 0, b)
        tw, tx, ty, tz = rw * a - rz * b, rx * a + ry * b, ry * a - rx * b, rz * a + rw * b
        # qe = conj(q) * qd
        ew = w * tw + x * tx + y * ty + z * tz
        ex = w * tx - x * tw - y * tz + z * ty
        ey = w * ty + x * tz - y * tw - z * tx
        ez = w * tz - x * ty + y * tx - z * tw
        s = 2.0 if ew >= 0.0 else -2.0
        g0, g1, g2 = self.gain
        m0, m1, m2 = self.rate_max
        r0, r1, r2 = s * ex * g0, s * ey * g1, s * ez * g2
        return [-m0 if r0 < -m0 else (m0 if r0 > m0 else r0),
                -m1 if r1 < -m1 else (m1 if r1 > m1 else r1),
                -m2 if r2 < -m2 else (m2 if r2 > m2 else r2)]

    def update_reference(self, q, qd):
        """PX4 ``AttitudeControl::update`` with quaternion helpers (reference form)."""
        ez = _dcm_z(q)
        ezd = _dcm_z(qd)
        qr = _quat_between(ez, ezd)
        if abs(qr[1]) > 1.0 - 1e-5 or abs(qr[2]) > 1.0 - 1e-5:
            qr = qd
        else:
            qr = qmul(qr, q)
        qm = qmul(qconj(qr), qd)
        if qm[0] < 0.0:
            qm = (-qm[0], -qm[1], -qm[2], -qm[3])
        w0 = min(1.0, max(-1.0, qm[0]))
        w3 = min(1.0, max(-1.0, qm[3]))
        yw = self.yaw_w
        qd = qmul(qr, (math.cos(yw * math.acos(w0)), 0.0, 0.0, math.sin(yw * math.asin(w3))))
        qe = qmul(qconj(q), qd)
        s = 2.0 if qe[0] >= 0.0 else -2.0
        g = self.gain
        m = self.rate_max
        out = []
        for i in range(3):
            r = s * qe[i + 1] * g[i]
            out.append(-m[i] if r < -m[i] else (m[i] if r > m[i] else r))
        return out


class RateController:
    """PX4 ``RateControl``: rate setpoint -> normalized torque (-1..1, FRD axes)."""

    def __init__(self, p: ControlParams, dt: float):
        self.kp = tuple(p.rate_p)
        self.ki = tuple(p.rate_i)
        self.kd = tuple(p.rate_d)
        self.lim = tuple(p.rate_int_lim)
        self.dt = dt
        tau = 1.0 / (2.0 * math.pi * p.dgyro_cutoff_hz)
        self.alpha = dt / (dt + tau)
        self.reset()

    def reset(self) -> None:
        """Clear integrators and the derivative filter (on arming / disarming)."""
        self.integral = [0.0, 0.0, 0.0]
        self.accel = [0.0, 0.0, 0.0]
        self.prev = None

    def update(self, rates, rate_sp, landed: bool):
        """Torque for measured body rates (rad/s FRD); integral frozen while landed."""
        prev = self.prev if self.prev is not None else rates
        self.prev = rates
        dt = self.dt
        a = self.alpha
        acc = self.accel
        integ = self.integral
        kp, ki, kd, lim = self.kp, self.ki, self.kd, self.lim
        out = [0.0, 0.0, 0.0]
        for i in (0, 1, 2):
            r = rates[i]
            ai = acc[i] + a * ((r - prev[i]) / dt - acc[i])
            acc[i] = ai
            e = rate_sp[i] - r
            ii = integ[i]
            out[i] = kp[i] * e + ii - kd[i] * ai
            if not landed:
                f = e * 0.14323944878270581  # 1 / radians(400): PX4's i-factor
                f = 1.0 - f * f
                if f > 0.0:
                    v = ii + f * ki[i] * e * dt
                    li = lim[i]
                    integ[i] = -li if v < -li else (li if v > li else v)
        return out


class Mixer:
    """Quad-x control allocation, PX4-normalized: u_i = T + 0.707(r, p terms) + yaw term.

    Saturation as PX4's sequential desaturation: roll/pitch first scaled into the motor range,
    then thrust lowered so no motor exceeds 1; a motor below 0 is handled by MC_AIRMODE:
    0 (PX4's default) never raises thrust, roll/pitch are scaled down instead; 1 (roll/pitch
    airmode) raises thrust to keep full roll/pitch authority.  Yaw is clipped last."""

    RP = 0.7071067811865476

    def __init__(self, airmode: int = 0):
        # Per motor: roll coefficient (-y), pitch (+x), yaw (+spin), from ROTORS_FRD.
        self.coef = [(-sy * self.RP, sx * self.RP, spin) for sx, sy, spin in ROTORS_FRD]
        self.airmode = airmode

    def mix(self, torque, thrust: float):
        """Motor commands in [0, 1] for normalized torque (roll, pitch, yaw) and thrust."""
        r, p, y = torque
        k = self.RP
        # motors 1..4 (ROTORS_FRD): roll -y, pitch +x, yaw +spin
        a = k * (-r + p)
        b = k * (r - p)
        c = k * (r + p)
        d = k * (-r - p)
        lo = min(a, b, c, d)
        hi = max(a, b, c, d)
        if hi - lo > 1.0:
            s = 1.0 / (hi - lo)
            a, b, c, d, lo, hi = a * s, b * s, c * s, d * s, lo * s, hi * s
        if thrust + hi > 1.0:
            thrust = 1.0 - hi
        elif thrust + lo < 0.0:
            if self.airmode:
                if thrust > 0.0:
                    thrust = min(-lo, 1.0 - hi)
            else:  # never raise thrust: shrink roll/pitch until the lowest motor sits at 0
                s = max(0.0, thrust) / -lo
                a, b, c, d = a * s, b * s, c * s, d * s
        u1 = thrust + a + y
        u2 = thrust + b + y
        u3 = thrust + c - y
        u4 = thrust + d - y
        return [0.0 if u1 < 0.0 else (1.0 if u1 > 1.0 else u1),
                0.0 if u2 < 0.0 else (1.0 if u2 > 1.0 else u2),
                0.0 if u3 < 0.0 else (1.0 if u3 > 1.0 else u3),
                0.0 if u4 < 0.0 else (1.0 if u4 > 1.0 else u4)]


class PositionController:
    """PX4 ``PositionControl`` (simplified): NED position/velocity setpoints -> (q_sp, thrust).

    Position P (MPC_XY_P, MPC_Z_P) -> velocity PID (MPC_*_VEL_*_ACC) -> acceleration ->
    thrust vector through the hover thrust, tilt limited (MPC_TILTMAX_AIR) -> attitude with the
    yaw setpoint (PX4 ``bodyzToAttitude``).  ``None`` entries in a setpoint are "not set".
    """

    def __init__(self, p: ControlParams, hover_thrust: float, gravity: float, dt: float):
        self.p = p
        self.hover = hover_thrust
        self.g = gravity
        self.dt = dt
        self.tilt_max = math.radians(p.tilt_max_deg)
        self.reset()

    def reset(self) -> None:
        """Clear the velocity integrators (on takeoff, mode change from attitude control)."""
        self.vel_int = [0.0, 0.0, 0.0]
        self.prev_vel = None
        self.vel_dot = [0.0, 0.0, 0.0]
        self.v_sp_xy = 0.0            # horizontal speed setpoint of the last update

    def update(self, pos, vel, pos_sp, vel_sp, yaw_sp: float, vel_up_max: float,
               vel_down_max: float, acc_ff=None, vel_xy_max: float | None = None,
               acc_xy_max: float | None = None):
        """Attitude setpoint and collective thrust (0..1) for NED pos/vel (m, m/s);
        ``vel_xy_max`` overrides MPC_XY_VEL_MAX (auto modes fly at their cruise speed);
        ``acc_xy_max`` (MPC_ACC_HOR, auto modes): the horizontal speed setpoint grows by at
        most that much per second, as PX4's auto trajectory accelerates (braking is left to
        the position loop; no jerk limit)."""
        p = self.p
        kpos = (p.pos_p[0], p.pos_p[0], p.pos_p[1])
        kv = (p.vel_p[0], p.vel_p[0], p.vel_p[1])
        ki = (p.vel_i[0], p.vel_i[0], p.vel_i[1])
        kd = (p.vel_d[0], p.vel_d[0], p.vel_d[1])
        v_sp = [0.0, 0.0, 0.0]
        for i in range(3):
            ff = vel_sp[i] if vel_sp is not None and vel_sp[i] is not None else 0.0
            if pos_sp is not None and pos_sp[i] is not None:
                ff += kpos[i] * (pos_sp[i] - pos[i])
            v_sp[i] = ff
        vxy = math.hypot(v_sp[0], v_sp[1])
        xy_max = p.vel_xy_max if vel_xy_max is None else vel_xy_max
        if vxy > xy_max:
            v_sp[0] *= xy_max / vxy
            v_sp[1] *= xy_max / vxy
            vxy = xy_max
        if acc_xy_max is not None:
            cap = self.v_sp_xy + acc_xy_max * self.dt
            if vxy > cap:
                v_sp[0] *= cap / vxy
                v_sp[1] *= cap / vxy
                vxy = cap
        self.v_sp_xy = vxy
        v_sp[2] = min(vel_down_max, max(-vel_up_max, v_sp[2]))
        prev = self.prev_vel if self.prev_vel is not None else vel
        acc = [0.0, 0.0, 0.0]
        for i in range(3):
            self.vel_dot[i] += 0.3 * ((vel[i] - prev[i]) / self.dt - self.vel_dot[i])
            e = v_sp[i] - vel[i]
            a = kv[i] * e + self.vel_int[i] - kd[i] * self.vel_dot[i]
            if acc_ff is not None and acc_ff[i] is not None:
                a += acc_ff[i]
            acc[i] = a
            self.vel_int[i] = min(self.g, max(-self.g, self.vel_int[i] + ki[i] * e * self.dt))
        self.prev_vel = tuple(vel)
        return self.thrust_to_attitude(acc, yaw_sp)

    def thrust_to_attitude(self, acc, yaw_sp: float):
        """Acceleration setpoint (NED, m/s^2) -> (q_sp, thrust 0..1), PX4's conventions."""
        p = self.p
        g = self.g
        bx, by, bz = -acc[0], -acc[1], g
        n = math.sqrt(bx * bx + by * by + bz * bz)
        bx, by, bz = bx / n, by / n, bz / n          # desired body z (FRD "down") in NED
        tilt = math.acos(max(-1.0, min(1.0, bz)))
        if tilt > self.tilt_max:
            h = math.hypot(bx, by)
            s = math.sin(self.tilt_max) / h
            bx, by, bz = bx * s, by * s, math.cos(self.tilt_max)
        coll = (acc[2] * (self.hover / g) - self.hover) / bz
        thrust = min(p.thrust_max, max(p.thrust_min, -coll))
        # PX4 bodyzToAttitude(body_z, yaw_sp): body x orthogonal to z along the yaw.
        zx, zy, zz = bx, by, bz
        yx, yy = -math.sin(yaw_sp), math.cos(yaw_sp)
        xx, xy, xz = yy * zz, -yx * zz, yx * zy - yy * zx
        if zz < 0.0:
            xx, xy, xz = -xx, -xy, -xz
        xn = math.sqrt(xx * xx + xy * xy + xz * xz)
        xx, xy, xz = xx / xn, xy / xn, xz / xn
        yx2, yy2, yz2 = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
        return _quat_from_columns((xx, xy, xz), (yx2, yy2, yz2), (zx, zy, zz)), thrust


def _quat_from_columns(c0, c1, c2):
    """Quaternion of the rotation matrix with columns c0, c1, c2 (Shepperd's method)."""
    m00, m10, m20 = c0
    m01, m11, m21 = c1
    m02, m12, m22 = c2
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = math.sqrt(1.0 + m00 - m11 - m22) * 2.0
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = math.sqrt(1.0 + m11 - m00 - m22) * 2.0
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = math.sqrt(1.0 + m22 - m00 - m11) * 2.0
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q
