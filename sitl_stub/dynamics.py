"""MuJoCo stepping of the vehicle, frame conversion to NED/FRD, wind, mass error, pose noise.

World = (north, west, up), body = (forward, left, up) inside MuJoCo (SPEC §9); everything that
leaves this module is local NED (m, m/s) and body FRD (rad/s), quaternions ``(w, x, y, z)``
FRD -> NED.  Conversion: ``p_ned = (n, -w, -u)``; the quaternion is conjugated by a half turn
about x, ``q_ned_frd = (w, x, -y, -z)``; body rates ``(p, -q, -r)``.

The free joint's ``qvel`` holds the world-frame linear velocity and the body-frame angular
velocity, so per-DOF damping gives SIH's linear drag ``-KDV v`` and angular damping ``-KDW w``;
wind (``wind.WindModel``: steady + Dryden-like gusts) adds the force ``KDV * wind``, so the drag
acts on the air-relative velocity: ``-KDV (v - wind)``.
"""

from __future__ import annotations

import math
from collections import deque

import mujoco
import numpy as np

from sitl_stub.config import SimConfig
from sitl_stub.model import build_model
from sitl_stub.wind import WindModel

__all__ = ["Dynamics"]


class Dynamics:
    """The simulated vehicle: motor commands in, true state out (NED/FRD)."""

    def __init__(self, cfg: SimConfig):
        v = cfg.vehicle
        d = cfg.disturbances
        self.params = v
        self.true_mass_kg = v.mass_kg * (1.0 + d.mass_error)
        self.model = build_model(v, self.true_mass_kg)
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        self.rng = np.random.default_rng(d.seed)
        self.dist = d
        self.wind = WindModel(d.wind_mean_ned, d.wind_gust_std, d.wind_gust_scale_m,
                              d.wind_gust_airspeed_min, seed=d.seed + 1)
        self._wind = self.wind.wind_ned
        self._wind_t = 0.0
        self._history: deque = deque()
        mujoco.mj_forward(self.model, self.data)
        self._qpos = self.data.qpos
        self._qvel = self.data.qvel
        self._ctrl = self.data.ctrl
        self.rest_height_m = v.leg_height_m
        self._apply_wind()

    # -- stepping ---------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """Simulation time since start (s)."""
        return float(self.data.time)

    def set_motors(self, u) -> None:
        """Normalized motor commands (4 values, 0..1, PX4 motor order); lagged by SIH_T_TAU."""
        c = self._ctrl
        c[0], c[1], c[2], c[3] = u

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps with the motor commands held."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    def update_wind(self) -> None:
        """Advance the gusts to the simulation time (call at a low rate, e.g. 50 Hz)."""
        if self.dist.wind_gust_std <= 0.0:
            return
        t = float(self.data.time)
        qv = self._qvel
        self._wind = self.wind.step(t - self._wind_t, (qv[0], -qv[1], -qv[2]))
        self._wind_t = t
        self._apply_wind()

    def set_wind_mean(self, mean_ned) -> None:
        """Change the steady wind (m/s, NED) from now on, e.g. a gust front in a test."""
        self.wind.mean = np.array(mean_ned, dtype=float).reshape(3)
        self._wind = self.wind.wind_ned
        self._apply_wind()

    def _apply_wind(self) -> None:
        w = self._wind
        k = self.params.drag_linear
        # NED -> world (north, west, up)
        self.data.xfrc_applied[1, 0:3] = (k * w[0], -k * w[1], -k * w[2])

    @property
    def wind_ned(self) -> tuple:
        """Current wind (m/s, NED)."""
        return tuple(float(x) for x in self._wind)

    # -- state --------------------------------------------------------------------------------
    def state(self):
        """True state: (position_ned, velocity_ned, q_ned_frd, rates_frd) as float tuples."""
        qp = self._qpos.tolist()
        qv = self._qvel.tolist()
        return ((qp[0], -qp[1], -qp[2]), (qv[0], -qv[1], -qv[2]),
                (qp[3], qp[4], -qp[5], -qp[6]), (qv[3], -qv[4], -qv[5]))

    def motor_outputs(self) -> list:
        """Lagged motor states (0..1), PX4 motor order."""
        return self.data.act.tolist()

    def on_ground(self) -> bool:
        """True when a landing leg touches the ground plane."""
        return self.data.ncon > 0

    def reset_pose(self, position_ned=(0.0, 0.0, None), q_ned_frd=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Place the vehicle (z None = resting on the ground), at rest, motors off."""
        d = self.data
        mujoco.mj_resetData(self.model, d)
        z = -self.rest_height_m if position_ned[2] is None else position_ned[2]
        d.qpos[0:3] = (position_ned[0], -position_ned[1], -z)
        w, x, y, zq = q_ned_frd
        d.qpos[3:7] = (w, x, -y, -zq)
        mujoco.mj_forward(self.model, d)
        self._wind_t = 0.0
        self._apply_wind()
        self._history.clear()

    # -- what the autopilot's estimator would publish ---------------------------------------
    def record_history(self) -> None:
        """Keep the true state for pose latency (only when latency is enabled)."""
        if self.dist.pose_latency_s > 0.0:
            t = self.data.time
            self._history.append((t, self.state()))
            horizon = t - self.dist.pose_latency_s - 1.0
            while self._history and self._history[0][0] < horizon:
                self._history.popleft()

    def measured_state(self):
        """Published estimate: true state delayed by ``pose_latency_s`` (history kept at the
        50 Hz position-loop ticks, so the delay is quantized to 20 ms) plus Gaussian noise."""
        d = self.dist
        s = self.state()
        if d.pose_latency_s > 0.0 and self._history:
            t_want = self.data.time - d.pose_latency_s + 1e-9
            for t, st in reversed(self._history):
                if t <= t_want:
                    s = st
                    break
            else:
                s = self._history[0][1]
        if d.pose_noise_pos_m <= 0.0 and d.pose_noise_vel_mps <= 0.0 and d.pose_noise_att_deg <= 0.0:
            return s
        pos, vel, q, rates = s
        r = self.rng.normal(0.0, 1.0, 9)
        pos = tuple(p + d.pose_noise_pos_m * e for p, e in zip(pos, r[0:3]))
        vel = tuple(v + d.pose_noise_vel_mps * e for v, e in zip(vel, r[3:6]))
        if d.pose_noise_att_deg > 0.0:
            h = 0.5 * math.radians(d.pose_noise_att_deg)
            dq = (1.0, h * r[6], h * r[7], h * r[8])
            w, x, y, z = q
            a = (w * dq[0] - x * dq[1] - y * dq[2] - z * dq[3],
                 w * dq[1] + x * dq[0] + y * dq[3] - z * dq[2],
                 w * dq[2] - x * dq[3] + y * dq[0] + z * dq[1],
                 w * dq[3] + x * dq[2] - y * dq[1] + z * dq[0])
            n = math.sqrt(sum(c * c for c in a))
            q = tuple(float(c / n) for c in a)
        return (tuple(map(float, pos)), tuple(map(float, vel)), q, rates)
