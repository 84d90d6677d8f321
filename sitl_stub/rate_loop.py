"""The physics-rate part of the flight stack: attitude P (at its rate), rate PID, mixer, mj_step.

``run_rate_loop`` runs the ``m`` physics steps between two position-loop ticks, where the
attitude and thrust setpoints are constant. It is ``run_rate_loop_reference`` (one call of
``AttitudeController.update``, ``RateController.update`` and ``Mixer.mix`` per step) fused
into one loop (issue 13): the rate controller's state lives in locals for the ``m`` steps and
no tuple or list is built per step; the same float operations in the same order, so the two
fly bit for bit the same (a test holds it). MuJoCo's ``qpos`` / ``qvel`` are read directly:
q FRD->NED = (w, x, -y, -z), rates FRD = (p, -q, -r).
"""

from __future__ import annotations

import mujoco

__all__ = ["run_rate_loop", "run_rate_loop_reference"]

_I_FACTOR = 0.14323944878270581     # 1 / radians(400): PX4's rate-integral factor
_RP = 0.7071067811865476            # Mixer.RP


def run_rate_loop_reference(sim, k: int, m: int, direct, q_sp, thrust: float, landed: bool,
                            rate_sp):
    """``m`` steps from step ``k``, one controller call each; (k, rate_sp, motor command)."""
    data = sim.dyn.data
    model = sim.dyn.model
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    step = mujoco.mj_step
    att_update, rate_update, mix = sim.att.update, sim.rate.update, sim.mixer.mix
    att_div = sim.att_div
    u = sim.motor_cmd
    for _ in range(m):
        w, x, y, z = qpos[3:7].tolist()
        p, q, r = qvel[3:6].tolist()
        if direct is not None:
            rate_sp = direct
        elif k % att_div == 0:
            rate_sp = att_update((w, x, -y, -z), q_sp)
        u = mix(rate_update((p, -q, -r), rate_sp, landed), thrust)
        ctrl[0], ctrl[1], ctrl[2], ctrl[3] = u
        step(model, data)
        k += 1
    return k, rate_sp, u


def run_rate_loop(sim, k: int, m: int, direct, q_sp, thrust: float, landed: bool, rate_sp):
    """``run_rate_loop_reference`` fused: same signature, same result."""
    if m <= 0:
        return k, rate_sp, sim.motor_cmd
    data = sim.dyn.data
    model = sim.dyn.model
    qpos, qvel, ctrl = data.qpos, data.qvel, data.ctrl
    step = mujoco.mj_step
    att_update = sim.att.update
    att_div = sim.att_div
    rc = sim.rate
    kp0, kp1, kp2 = rc.kp
    ki0, ki1, ki2 = rc.ki
    kd0, kd1, kd2 = rc.kd
    l0, l1, l2 = rc.lim
    dt, alpha = rc.dt, rc.alpha
    acc, integ = rc.accel, rc.integral
    a0, a1, a2 = acc
    i0, i1, i2 = integ
    prev = rc.prev
    airmode = sim.mixer.airmode
    integrate = not landed
    for _ in range(m):
        w, x, y, z = qpos[3:7].tolist()
        g0, gq, gr = qvel[3:6].tolist()
        g1, g2 = -gq, -gr
        if direct is not None:
            rate_sp = direct
        elif k % att_div == 0:
            rate_sp = att_update((w, x, -y, -z), q_sp)
        if prev is None:
            v0, v1, v2 = g0, g1, g2
        else:
            v0, v1, v2 = prev
        prev = (g0, g1, g2)
        s0, s1, s2 = rate_sp[0], rate_sp[1], rate_sp[2]
        # RateController.update, axis by axis
        a0 = a0 + alpha * ((g0 - v0) / dt - a0)
        e0 = s0 - g0
        o0 = kp0 * e0 + i0 - kd0 * a0
        a1 = a1 + alpha * ((g1 - v1) / dt - a1)
        e1 = s1 - g1
        o1 = kp1 * e1 + i1 - kd1 * a1
        a2 = a2 + alpha * ((g2 - v2) / dt - a2)
        e2 = s2 - g2
        o2 = kp2 * e2 + i2 - kd2 * a2
        if integrate:
            f = e0 * _I_FACTOR
            f = 1.0 - f * f
            if f > 0.0:
                v = i0 + f * ki0 * e0 * dt
                i0 = -l0 if v < -l0 else (l0 if v > l0 else v)
            f = e1 * _I_FACTOR
            f = 1.0 - f * f
            if f > 0.0:
                v = i1 + f * ki1 * e1 * dt
                i1 = -l1 if v < -l1 else (l1 if v > l1 else v)
            f = e2 * _I_FACTOR
            f = 1.0 - f * f
            if f > 0.0:
                v = i2 + f * ki2 * e2 * dt
                i2 = -l2 if v < -l2 else (l2 if v > l2 else v)
        # Mixer.mix(torque (o0, o1, o2), thrust)
        ma = _RP * (-o0 + o1)
        mb = _RP * (o0 - o1)
        mc = _RP * (o0 + o1)
        md = _RP * (-o0 - o1)
        lo = min(ma, mb, mc, md)
        hi = max(ma, mb, mc, md)
        if hi - lo > 1.0:
            sc = 1.0 / (hi - lo)
            ma, mb, mc, md, lo, hi = ma * sc, mb * sc, mc * sc, md * sc, lo * sc, hi * sc
        t = thrust
        if t + hi > 1.0:
            t = 1.0 - hi
        elif t + lo < 0.0:
            if airmode:
                if t > 0.0:
                    t = min(-lo, 1.0 - hi)
            else:
                sc = max(0.0, t) / -lo
                ma, mb, mc, md = ma * sc, mb * sc, mc * sc, md * sc
        u1 = t + ma + o2
        u2 = t + mb + o2
        u3 = t + mc - o2
        u4 = t + md - o2
        u1 = 0.0 if u1 < 0.0 else (1.0 if u1 > 1.0 else u1)
        u2 = 0.0 if u2 < 0.0 else (1.0 if u2 > 1.0 else u2)
        u3 = 0.0 if u3 < 0.0 else (1.0 if u3 > 1.0 else u3)
        u4 = 0.0 if u4 < 0.0 else (1.0 if u4 > 1.0 else u4)
        ctrl[0], ctrl[1], ctrl[2], ctrl[3] = u1, u2, u3, u4
        step(model, data)
        k += 1
    acc[0], acc[1], acc[2] = a0, a1, a2
    integ[0], integ[1], integ[2] = i0, i1, i2
    rc.prev = prev
    return k, rate_sp, [u1, u2, u3, u4]
