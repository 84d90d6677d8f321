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


def quat_from_euler(roll: float, pitch: float, yaw: float):
    """Quaternion of ZYX Euler angles (rad), FRD -> NED."""
    cr, sr = math.cos(roll * 0.5), math.sin(roll * 0.5)
    cp, sp = math.cos(pitch * 0.5), math.sin(pitch * 0.5)
    cy, sy = math.cos(yaw * 0.5), math.sin(yaw * 0.5)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q):
    """ZYX Euler angles (roll, pitch, yaw) in rad of an FRD -> NED quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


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
        self.gain = (p.roll_p, p.pitch_p, p.yaw_p)
        self.rate_max = tuple(math.radians(v) for v in
                              (p.roll_rate_max_deg, p.pitch_rate_max_deg, p.yaw_rate_max_deg))
        self.yaw_w = p.yaw_weight

    def update(self, q, qd):
        """Rate setpoint for attitude q and setpoint qd (unit quaternions, FRD -> NED)."""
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
        dt = self.dt
        a = self.alpha
        acc = self.accel
        integ = self.integral
        out = [0.0, 0.0, 0.0]
        for i in range(3):
            acc[i] += a * ((rates[i] - prev[i]) / dt - acc[i])
            e = rate_sp[i] - rates[i]
            out[i] = self.kp[i] * e + integ[i] - self.kd[i] * acc[i]
            if not landed:
                f = e / 6.981317  # radians(400): PX4's i-factor shrinks I growth on big errors
                f = 1.0 - f * f
                if f > 0.0:
                    v = integ[i] + f * self.ki[i] * e * dt
                    lim = self.lim[i]
                    integ[i] = -lim if v < -lim else (lim if v > lim else v)
        self.prev = rates
        return out


class Mixer:
    """Quad-x control allocation, PX4-normalized: u_i = T + 0.707(r, p terms) + yaw term."""

    RP = 0.7071067811865476

    def __init__(self):
        # Per motor: roll coefficient (-y), pitch (+x), yaw (+spin), from ROTORS_FRD.
        self.coef = [(-sy * self.RP, sx * self.RP, spin) for sx, sy, spin in ROTORS_FRD]

    def mix(self, torque, thrust: float):
        """Motor commands in [0, 1]; roll/pitch authority scaled, then thrust shifted, on
        saturation (PX4 sequential desaturation, airmode off), yaw clipped last."""
        r, p, y = torque
        rp = [cr * r + cp * p for cr, cp, _ in self.coef]
        lo, hi = min(rp), max(rp)
        if hi - lo > 1.0:
            k = 1.0 / (hi - lo)
            rp = [v * k for v in rp]
            lo, hi = lo * k, hi * k
        if thrust + hi > 1.0:
            thrust = 1.0 - hi
        elif thrust + lo < 0.0:
            thrust = min(-lo, 1.0 - hi) if thrust > 0.0 else thrust
        u = []
        for (_, _, cy), v in zip(self.coef, rp):
            m = thrust + v + cy * y
            u.append(0.0 if m < 0.0 else (1.0 if m > 1.0 else m))
        return u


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

    def update(self, pos, vel, pos_sp, vel_sp, yaw_sp: float, vel_up_max: float,
               vel_down_max: float, acc_ff=None):
        """Attitude setpoint and collective thrust (0..1) for NED pos/vel (m, m/s)."""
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
        if vxy > p.vel_xy_max:
            v_sp[0] *= p.vel_xy_max / vxy
            v_sp[1] *= p.vel_xy_max / vxy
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
