"""The simulated vehicle with its PX4-like flight stack: physics + inner loop + autopilot.

No I/O and no clocks: ``run_steps(n)`` advances ``n`` physics steps (of ``dt`` seconds); the
server decides how many steps lie between two events (telemetry, log, setpoint).  Rates:
physics and rate loop at ``vehicle.physics_rate_hz`` (250 Hz default), attitude loop at
``control.attitude_rate_hz`` (250 Hz, PX4's), position loop and autopilot at 50 Hz.  While the
motors are off (disarmed) the physics is stepped in batches of ``mj_step(nstep=...)``.
"""

from __future__ import annotations

import math

import mujoco

from mavwire.frames import yaw_from_quat
from sitl_stub.battery import Battery
from sitl_stub.autopilot import AttitudeSetpoint, Autopilot, Mode, PositionSetpoint
from sitl_stub.config import SimConfig
from sitl_stub.dynamics import Dynamics
from sitl_stub.inner_loop import AttitudeController, Mixer, PositionController, RateController
from sitl_stub.model import hover_thrust
from sitl_stub.rate_loop import run_rate_loop, run_rate_loop_reference

__all__ = ["Simulation", "POSITION_RATE_HZ"]

POSITION_RATE_HZ = 50.0
_HOLD_MODES = (Mode.LOITER, Mode.POSCTL, Mode.ALTCTL)


class Simulation:
    """Vehicle + controllers + autopilot, stepped in simulation time."""

    def __init__(self, cfg: SimConfig):
        self.cfg = cfg
        self.dyn = Dynamics(cfg)
        self.dt = self.dyn.dt
        c = cfg.control
        self.hover = c.hover_thrust if c.hover_thrust is not None else hover_thrust(cfg.vehicle)
        rate_hz = 1.0 / self.dt
        self.att_div = max(1, round(rate_hz / c.attitude_rate_hz))
        self.pos_div = max(1, round(rate_hz / POSITION_RATE_HZ))
        self.att = AttitudeController(c)
        self.rate = RateController(c, self.dt)
        self.mixer = Mixer(c.airmode)
        self.pos = PositionController(c, self.hover, cfg.vehicle.gravity, self.dt * self.pos_div)
        self.autopilot = Autopilot(cfg.autopilot, self.hover)
        v = cfg.vehicle
        self.battery = Battery(v.battery_capacity_mah, v.battery_cells, v.battery_full_current_a)
        self.step_count = 0
        self.q_sp = (1.0, 0.0, 0.0, 0.0)
        self.thrust_sp = 0.0
        self.rate_sp = [0.0, 0.0, 0.0]
        self.direct_rates = None          # offboard body-rate setpoint bypassing attitude P
        self.position_target = None       # (pos_sp, vel_sp, acc_sp, yaw) of the position loop
        self.motors_on = False
        self._pos_active = False
        self.motor_cmd = [0.0, 0.0, 0.0, 0.0]
        self.state = self.dyn.state()
        self.on_ground = True
        self.reference_rate_loop = False   # True: one controller call per step (tests)

    @property
    def time_s(self) -> float:
        """Simulation time (s) = steps * dt."""
        return self.step_count * self.dt

    # -- the loop -------------------------------------------------------------------------------
    def run_steps(self, n: int) -> None:
        """Advance ``n`` physics steps, running the flight stack at its rates.

        Between two position-loop ticks the setpoints are constant and the physics-rate loop
        runs fused (``rate_loop.run_rate_loop``; ``reference_rate_loop`` selects the one call
        per controller per step it is checked against); with the motors off nothing runs
        between position ticks and the physics is batched (``mj_step`` with ``nstep``)."""
        dyn = self.dyn
        pos_div = self.pos_div
        model, data = dyn.model, dyn.data
        step = mujoco.mj_step
        rate_loop = run_rate_loop_reference if self.reference_rate_loop else run_rate_loop
        k = self.step_count
        while n > 0:
            if k % pos_div == 0:
                self.step_count = k
                self.state = dyn.state()
                self._outer(self.state)
            m = min(n, pos_div - (k % pos_div))
            if not self.motors_on:
                step(model, data, m)
                k += m
            else:
                k, self.rate_sp, self.motor_cmd = rate_loop(
                    self, k, m, self.direct_rates, self.q_sp, self.thrust_sp,
                    self.autopilot.landed, self.rate_sp)
            n -= m
        self.step_count = k
        self.state = dyn.state()

    def run_rows(self, t_end: float, next_row: float, period: float, on_row) -> float:
        """Step to every row time (every ``period`` s from ``next_row``) before ``t_end``,
        calling ``on_row(self)`` at the first step at or after each; the next row's time. The
        same steps as one ``run_steps`` per row (a lockstep server logs ground truth so)."""
        while next_row < t_end - 1e-9:
            n = int(math.ceil((next_row - self.time_s - 1e-9) / self.dt))
            if n > 0:
                self.run_steps(n)
            on_row(self)
            next_row += period
            if next_row <= self.time_s:
                next_row = self.time_s + period
        return next_row

    def _outer(self, state) -> None:
        """50 Hz: ground contact, autopilot logic, mode-dependent setpoint generation."""
        ap = self.autopilot
        dyn = self.dyn
        dyn.record_history()
        dyn.update_wind()
        self.on_ground = dyn.on_ground() or (-state[0][2] - dyn.rest_height_m) < 0.02
        was_armed = ap.armed
        self.battery.update(self.dt * self.pos_div, self.motor_cmd, was_armed)
        ap.tick(self.time_s, state, self.on_ground, self.thrust_sp)
        if not ap.armed:
            if was_armed or self.motors_on:
                self._motors_off()
            return
        if not was_armed:
            self.rate.reset()
        self.motors_on = True
        self.direct_rates = None
        mode = ap.mode
        if mode == Mode.OFFBOARD and ap.setpoint is not None:
            sp = ap.setpoint
            if isinstance(sp, AttitudeSetpoint):
                self._pos_active = False
                self.position_target = None
                self.thrust_sp = sp.thrust
                if sp.q is not None:
                    self.q_sp = sp.q
                    if sp.rates is not None:
                        self.direct_rates = None
                else:
                    self.direct_rates = list(sp.rates)
                return
            yaw = sp.yaw if sp.yaw is not None else yaw_from_quat(state[2])
            if all(v is None for v in sp.position + sp.velocity):
                acc = [a if a is not None else 0.0 for a in sp.acceleration]
                self._pos_active = False
                self.position_target = ((None,) * 3, (None,) * 3, tuple(acc), yaw)
                self.q_sp, self.thrust_sp = self.pos.thrust_to_attitude(acc, yaw)
                return
            self._position_control(state, sp.position, sp.velocity, sp.acceleration, yaw,
                                   self.cfg.control.vel_up_max, self.cfg.control.vel_down_max)
            return
        idle = ap.landed and ap.manual is None and (mode in _HOLD_MODES + (Mode.LAND,)
                                                    or ap.nav_landing)
        if idle:
            self._pos_active = False
            self.position_target = None
            self.thrust_sp = 0.0
            self.q_sp = state[2]
            self.rate.reset()
            return
        hp = ap.hold_position or state[0]
        c = self.cfg.control
        if mode == Mode.TAKEOFF:
            self._position_control(state, hp, None, None, ap.hold_yaw,
                                   min(c.vel_up_max, self.cfg.autopilot.takeoff_speed),
                                   c.vel_down_max)
        elif mode == Mode.LAND or ap.nav_landing:
            self._position_control(state, (hp[0], hp[1], None), (None, None, ap.land_speed),
                                   None, ap.hold_yaw, c.vel_up_max, ap.land_speed)
        elif ap.manual is not None:   # POSCTL / ALTCTL sticks
            self._position_control(state, ap.manual[0], ap.manual[1], None, ap.hold_yaw,
                                   c.vel_up_max, c.vel_down_max)
        else:  # hold-like modes in the air
            self._position_control(state, hp, None, None, ap.hold_yaw, c.vel_up_max,
                                   c.vel_down_max, ap.cruise_speed(), c.acc_hor)

    def _position_control(self, state, pos_sp, vel_sp, acc_ff, yaw, up_max, down_max,
                          xy_max=None, acc_xy=None) -> None:
        self.position_target = (pos_sp, vel_sp, acc_ff, yaw)
        if not self._pos_active:
            self.pos.reset()
            self._pos_active = True
        self.q_sp, self.thrust_sp = self.pos.update(state[0], state[1], pos_sp, vel_sp, yaw,
                                                    up_max, down_max, acc_ff, xy_max, acc_xy)

    def _motors_off(self) -> None:
        self.motors_on = False
        self.thrust_sp = 0.0
        self.motor_cmd = [0.0, 0.0, 0.0, 0.0]
        self.dyn.set_motors(self.motor_cmd)
        self.rate.reset()
        self._pos_active = False
        self.position_target = None

    def frame_reference(self) -> tuple:
        """(position NED, yaw) now: the origin of body and offset setpoint frames."""
        pos, _, q, _ = self.dyn.state()
        return tuple(pos), yaw_from_quat(q)

    # -- inspection -----------------------------------------------------------------------------
    def truth(self) -> dict:
        """Ground truth now: time (s), NED position/velocity, q FRD->NED, FRD rates, motors."""
        pos, vel, q, rates = self.dyn.state()
        ap = self.autopilot
        return {"t": self.time_s, "position_ned": pos, "velocity_ned": vel, "q": q,
                "rates_frd": rates, "motors": tuple(self.dyn.motor_outputs()),
                "armed": ap.armed, "mode": ap.mode, "landed": ap.landed,
                "thrust_sp": self.thrust_sp, "q_sp": self.q_sp}


# Offboard setpoints are constructed by the server from MAVLink; re-exported for its use.
__all__ += ["AttitudeSetpoint", "PositionSetpoint"]
