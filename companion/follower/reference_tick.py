"""The reference ``Follower`` tick (thesis §3.3.2–3.3.4): each part called through its class.

``Follower.tick`` runs ``companion.follower.fast_tick`` (the same equations, restructured for
speed, issue 13); this is the straightforward composition it is tested against, and the path
the fast tick hands over to in the cases it does not restructure (the thesis law, the start
and end of the path, the first tick). ``f`` is the ``Follower``; its state is updated exactly
as the fast tick updates it, so the two may alternate.
"""

from __future__ import annotations

import math

from companion.follower.attitude import acceleration_to_attitude
from companion.follower.command import FollowerCommand, tick_inputs
from companion.follower.handover import command_effect

__all__ = ["reference_tick", "advance_models"]


def advance_models(f, dt: float, v):
    """The in-flight identification's step (it may switch the inner-loop model) and the model's
    advance over ``dt``: ``(model, its state before)``. Shared by both ticks."""
    ad = f.adaptation
    if ad is not None:
        f._t += dt
        h = f.hover_thrust  # settled: within 2 % of its 1 s average
        f._h_slow += min(dt, 1.0) * (h - f._h_slow)
        kd = f.drag.k if f.drag is not None else 0.0
        if ad.observe(f._t, v, kd, abs(h - f._h_slow) < 0.02 * h):
            f._use_inner_loop(*ad.in_use)
    model = f.model
    before = model.state[:]
    model.advance(dt)
    return model, before


def reference_tick(f, dt: float, position_ned, velocity_ned, accel_ned=None) -> FollowerCommand:
    """One control step, ``dt`` seconds after the previous one (0 on the first tick).

    ``position_ned`` (m) and ``velocity_ned`` (m/s) are the vehicle's estimate;
    ``accel_ned`` (m/s^2, kinematic, NED) is optional: without it the hover-thrust
    estimator uses the difference of successive velocities. With no waypoint yet, the
    current position becomes the first waypoint (hold).
    """
    dt, p, v, a_meas = tick_inputs(dt, position_ned, velocity_ned, accel_ned)
    if f.spline.num_waypoints == 0:
        f.spline.append(p)
    ho = f._handover
    if ho is not None and not ho.started:  # a hovering vehicle's thrust is its hover
        f._seed_hover_from(ho.hover_seed(v))
    model, before = advance_models(f, dt, v)
    # Eq. 3.26: the error against the last computed target drives sigma.
    prev = f._prev_target
    if prev is None:
        prev = f.spline.evaluate(f.target.gamma).position
    err_prev = math.sqrt(
        (p[0] - prev[0]) ** 2 + (p[1] - prev[1]) ** 2 + (p[2] - prev[2]) ** 2
    )
    st = f.target.advance(dt, err_prev)
    if f.drag is not None:  # the blend sends the autopilot's command: no bias learnt from it
        f.drag.learn_bias = f._handover is None
    f.feed.update(dt, v, a_meas, before, model.state)
    pd = st.point.position
    if f.compensated:
        ref_now = f.target.reference()
        horizon = f._delay + 0.5 * dt
        p_hat, v_hat, a_hat = model.predict(p, v, horizon)
        tau_d = f._tau_d
        lead = horizon + tau_d
        ref_l = f.target.preview(lead)  # where the lag makes the command count
        # The reference at t + horizon: third-order Taylor from now, with the jerk of the
        # chord to the look-ahead (one spline evaluation less than a second preview).
        r0p, r0v, a0 = ref_now.position, ref_now.velocity, ref_now.acceleration
        al = ref_l.acceleration
        il = 1.0 / lead if lead > 0.0 else 0.0
        j0, j1, j2 = (al[0] - a0[0]) * il, (al[1] - a0[1]) * il, (al[2] - a0[2]) * il
        h1, h2 = horizon, 0.5 * horizon * horizon
        h3 = h2 * horizon / 3.0
        rp = (
            r0p[0] + r0v[0] * h1 + a0[0] * h2 + j0 * h3,
            r0p[1] + r0v[1] * h1 + a0[1] * h2 + j1 * h3,
            r0p[2] + r0v[2] * h1 + a0[2] * h2 + j2 * h3,
        )
        rv = (
            r0v[0] + a0[0] * h1 + j0 * h2,
            r0v[1] + a0[1] * h1 + j1 * h2,
            r0v[2] + a0[2] * h1 + j2 * h2,
        )
        ah = (a0[0] + j0 * h1, a0[1] + j1 * h1, a0[2] + j2 * h1)
        w = f._tau_t / tau_d if tau_d > 0.0 else 0.0
        kd = f.drag.k if f.drag is not None else 0.0
        bn, be = f.drag.bias if f.drag is not None else (0.0, 0.0)  # the wind's drag
        vl = ref_l.velocity
        ff = (al[0] + kd * vl[0] - bn, al[1] + kd * vl[1] - be, ah[2] + w * (al[2] - ah[2]))
        e_p = (p_hat[0] - rp[0], p_hat[1] - rp[1], p_hat[2] - rp[2])
        e_v = (v_hat[0] - rv[0], v_hat[1] - rv[1], v_hat[2] - rv[2])
        e_a = (
            a_hat[0] - kd * v_hat[0] + bn - ah[0],
            a_hat[1] - kd * v_hat[1] + be - ah[1],
            a_hat[2] - ah[2],
        )
        u = f.law.control(e_p, e_v, ff, dt, e_a)
        target_velocity = ref_now.velocity
    else:
        # Eq. 3.36 with h(gamma) of eq. 3.35, the reference velocity p_d' v_d (eq. 3.33).
        d1 = st.point.d1
        vd = st.v_d
        target_velocity = (d1[0] * vd, d1[1] * vd, d1[2] * vd)
        hx, hy, hz = st.h
        ff = (hx * vd, hy * vd, hz * vd)
        e_p = (p[0] - pd[0], p[1] - pd[1], p[2] - pd[2])
        tv_ = target_velocity
        e_v = (v[0] - tv_[0], v[1] - tv_[1], v[2] - tv_[2])
        u = f.law.control(e_p, e_v, ff, dt)
    hover = f.hover_thrust
    att = acceleration_to_attitude(
        u,
        f._yaw if f.yaw_planner is None else f.yaw_planner.update(dt, target_velocity[:2], p[:2], f.yaw_peak),
        f.mass,
        hover,
        max_tilt=f._max_tilt,
        thrust_min=f.config.thrust_min,
        thrust_max=f.config.thrust_max,
    )
    quat, thrust = att.quaternion, att.thrust
    tv = thrust * math.cos(att.roll) * math.cos(att.pitch)
    acc = att.acceleration_ned
    if f._handover is not None:
        quat, thrust = f._handover.apply(dt, quat, thrust)
        if f._handover.done:
            f._handover = None
        else:  # what the blended command does (eq. 3.38 with the estimate)
            acc, tv = command_effect(quat, thrust, hover)
    model.push((acc[0], acc[1], acc[2], tv))
    if f.adaptation is not None:
        f.adaptation.command(f._t, acc)
    f._prev_target = pd
    err = math.sqrt((p[0] - pd[0]) ** 2 + (p[1] - pd[1]) ** 2 + (p[2] - pd[2]) ** 2)
    return FollowerCommand(
        quat,
        thrust,
        att.roll,
        att.pitch,
        att.yaw,
        u,
        pd,
        target_velocity,
        err,
        st.gamma,
        f.spline.gamma_max,
        st.waiting_at_end,
        hover,
        f.law.saturated,
    )

