"""Controller parameters written at run time feed the running inner loop (PX4's
``updateParams`` in mc_att_control / mc_rate_control / mc_pos_control).

``GAINS`` maps each live parameter to the ``ControlParams`` field it sets (and the axis, for
the tuples) and to the range of PX4's parameter metadata (``mc_att_control_params.yaml``,
``mc_rate_control_params.yaml``, ``multicopter_position_control_{gain,limits}_params.yaml``).
A write outside the range is refused (the PARAM_VALUE echo keeps the old value).  PX4 itself
stores any value of the right type (its PARAM_SET handler has no range check; ground stations
enforce the metadata), so the refusal is the stub's guard against a gain that would make the
simulation diverge, not a PX4 behaviour.  ``MC_*RATE_K`` scales that axis' P, I and D as PX4's
``setPidGains(K * P, K * I, K * D)`` does.
"""

from __future__ import annotations

import dataclasses
import math

from sitl_stub.inner_loop import AttitudeController

__all__ = ["GAINS", "RATE_K", "ControllerGains"]

_INF = math.inf
# parameter -> (ControlParams field, tuple index or None, PX4 min, PX4 max)
GAINS = {
    "MC_ROLL_P": ("roll_p", None, 0.0, 12.0), "MC_PITCH_P": ("pitch_p", None, 0.0, 12.0),
    "MC_YAW_P": ("yaw_p", None, 0.0, 5.0), "MC_YAW_WEIGHT": ("yaw_weight", None, 0.0, 1.0),
    "MC_ROLLRATE_MAX": ("roll_rate_max_deg", None, 0.0, 1800.0),
    "MC_PITCHRATE_MAX": ("pitch_rate_max_deg", None, 0.0, 1800.0),
    "MC_YAWRATE_MAX": ("yaw_rate_max_deg", None, 0.0, 1800.0),
    "MC_ROLLRATE_P": ("rate_p", 0, 0.01, 0.5), "MC_PITCHRATE_P": ("rate_p", 1, 0.01, 0.6),
    "MC_YAWRATE_P": ("rate_p", 2, 0.0, 0.6),
    "MC_ROLLRATE_I": ("rate_i", 0, 0.0, _INF), "MC_PITCHRATE_I": ("rate_i", 1, 0.0, _INF),
    "MC_YAWRATE_I": ("rate_i", 2, 0.0, _INF),
    "MC_ROLLRATE_D": ("rate_d", 0, 0.0, 0.01), "MC_PITCHRATE_D": ("rate_d", 1, 0.0, _INF),
    "MC_YAWRATE_D": ("rate_d", 2, 0.0, _INF),
    "MPC_XY_P": ("pos_p", 0, 0.0, 2.0), "MPC_Z_P": ("pos_p", 1, 0.1, 1.5),
    "MPC_XY_VEL_P_ACC": ("vel_p", 0, 1.2, 5.0), "MPC_Z_VEL_P_ACC": ("vel_p", 1, 2.0, 15.0),
    "MPC_XY_VEL_I_ACC": ("vel_i", 0, 0.0, 60.0), "MPC_Z_VEL_I_ACC": ("vel_i", 1, 0.2, 3.0),
    "MPC_XY_VEL_D_ACC": ("vel_d", 0, 0.1, 2.0), "MPC_Z_VEL_D_ACC": ("vel_d", 1, 0.0, 2.0),
    "MPC_XY_VEL_MAX": ("vel_xy_max", None, 0.0, 20.0), "MPC_ACC_HOR": ("acc_hor", None, 2.0, 15.0),
    "MPC_Z_VEL_MAX_UP": ("vel_up_max", None, 0.5, 8.0),
    "MPC_Z_VEL_MAX_DN": ("vel_down_max", None, 0.5, 4.0),
    "MPC_TILTMAX_AIR": ("tilt_max_deg", None, 20.0, 89.0),
    "MPC_THR_MIN": ("thrust_min", None, 0.05, 0.5), "MPC_THR_MAX": ("thrust_max", None, 0.0, 1.0),
}
# MC_<axis>RATE_K: gain scale of that axis' rate PID (PX4 range 0.01..5)
RATE_K = {"MC_ROLLRATE_K": 0, "MC_PITCHRATE_K": 1, "MC_YAWRATE_K": 2}
_K_RANGE = (0.01, 5.0)


class ControllerGains:
    """Applies live controller-parameter writes to one ``Simulation``'s controllers."""

    def __init__(self, sim):
        self.sim = sim
        self.rate_k = [1.0, 1.0, 1.0]

    @staticmethod
    def handles(name: str) -> bool:
        return name in GAINS or name in RATE_K

    @staticmethod
    def in_range(name: str, value: float) -> bool:
        lo, hi = _K_RANGE if name in RATE_K else GAINS[name][2:]
        return math.isfinite(value) and lo <= value <= hi

    def current(self, name: str) -> float:
        """The value the controllers use now."""
        if name in RATE_K:
            return self.rate_k[RATE_K[name]]
        field, index, _, _ = GAINS[name]
        v = getattr(self.sim.cfg.control, field)
        return float(v if index is None else v[index])

    def apply(self, name: str, value: float) -> bool:
        """Set ``name`` to ``value`` in the running controllers; False (nothing changed) if
        out of PX4's range."""
        if not self.in_range(name, value):
            return False
        sim = self.sim
        c = sim.cfg.control
        if name in RATE_K:
            self.rate_k[RATE_K[name]] = float(value)
        else:
            field, index, _, _ = GAINS[name]
            if index is None:
                c = dataclasses.replace(c, **{field: float(value)})
            else:
                vals = list(getattr(c, field))
                vals[index] = float(value)
                c = dataclasses.replace(c, **{field: tuple(vals)})
            sim.cfg = dataclasses.replace(sim.cfg, control=c)
        self._install(c)
        return True

    def _install(self, c) -> None:
        """New gains into the controllers, their states (integrators, filters) kept."""
        sim = self.sim
        sim.att = AttitudeController(c)           # stateless: gains, rate limits, yaw weight
        k = self.rate_k
        rate = sim.rate
        rate.kp = tuple(k[i] * c.rate_p[i] for i in range(3))
        rate.ki = tuple(k[i] * c.rate_i[i] for i in range(3))
        rate.kd = tuple(k[i] * c.rate_d[i] for i in range(3))
        sim.pos.p = c
        sim.pos.tilt_max = math.radians(c.tilt_max_deg)
