"""PX4's multicopter parameter set as the stub serves it (PARAM_* protocol, SPEC §9).

The table holds what MAVSDK's action / offboard / mission / telemetry / param plugins and
QGroundControl's start-up read, with PX4 v1.15's defaults and types (``INT32`` values travel
bytewise-encoded in ``param_value``, as PX4 sends them with ``PARAM_ENCODE_BYTEWISE``).
Parameters the simulation models take their start value from the stub's config (SIH_*, the
controller gains, the autopilot timings); a write sticks (a later read and the PARAM_VALUE echo
carry the new value) and, for the live ones, changes the behaviour at once (``LIVE``: autopilot
timings; ``gains.GAINS``: the controller gains and limits, range-checked against PX4's
metadata; the navigator and failsafe ones are read from the table where they are used).
"""

from __future__ import annotations

import math
import struct

from sitl_stub.gains import GAINS, ControllerGains

__all__ = ["PX4_PARAMS", "LIVE", "INT32", "REAL32", "ParamStore"]

INT32, REAL32 = 6, 9          # MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32

# name -> (MAV_PARAM_TYPE, PX4 default); order = PARAM_VALUE param_index
PX4_PARAMS = {
    # system / airframe
    "SYS_AUTOSTART": (INT32, 10040), "SYS_AUTOCONFIG": (INT32, 0), "SYS_HITL": (INT32, 0),
    "SYS_HAS_MAG": (INT32, 1), "SYS_HAS_BARO": (INT32, 1), "MAV_SYS_ID": (INT32, 1),
    "MAV_COMP_ID": (INT32, 1), "MAV_TYPE": (INT32, 2), "CAL_ACC0_ID": (INT32, 1310988),
    "CAL_GYRO0_ID": (INT32, 1310988), "CAL_MAG0_ID": (INT32, 197388),
    "SDLOG_MODE": (INT32, 0), "CBRK_USB_CHK": (INT32, 197848), "SYS_FAILURE_EN": (INT32, 0),
    # commander
    "COM_OF_LOSS_T": (REAL32, 1.0), "COM_OBL_RC_ACT": (INT32, 0), "COM_RC_LOSS_T": (REAL32, 0.5),
    "COM_RC_IN_MODE": (INT32, 3), "COM_RCL_EXCEPT": (INT32, 0), "COM_DL_LOSS_T": (INT32, 10),
    "COM_DISARM_LAND": (REAL32, 2.0), "COM_DISARM_PRFLT": (REAL32, 10.0),
    "COM_FAIL_ACT_T": (REAL32, 5.0), "COM_ARM_WO_GPS": (INT32, 1), "COM_LOW_BAT_ACT": (INT32, 0),
    "COM_FLTMODE1": (INT32, -1), "COM_FLTMODE2": (INT32, -1), "COM_FLTMODE3": (INT32, -1),
    "COM_FLTMODE4": (INT32, -1), "COM_FLTMODE5": (INT32, -1), "COM_FLTMODE6": (INT32, -1),
    # navigator: missions, RTL, failsafe actions
    "NAV_ACC_RAD": (REAL32, 10.0), "NAV_MC_ALT_RAD": (REAL32, 0.8),
    "NAV_LOITER_RAD": (REAL32, 80.0), "NAV_RCL_ACT": (INT32, 2), "NAV_DLL_ACT": (INT32, 0),
    "MIS_TAKEOFF_ALT": (REAL32, 2.5), "MIS_YAW_TMT": (REAL32, -1.0),
    "RTL_RETURN_ALT": (REAL32, 60.0), "RTL_DESCEND_ALT": (REAL32, 30.0),
    "RTL_LAND_DELAY": (REAL32, 0.0), "RTL_MIN_DIST": (REAL32, 10.0), "RTL_TYPE": (INT32, 0),
    "GF_ACTION": (INT32, 2), "GF_MAX_HOR_DIST": (REAL32, 0.0), "GF_MAX_VER_DIST": (REAL32, 0.0),
    # position control
    "MPC_XY_VEL_MAX": (REAL32, 12.0), "MPC_XY_CRUISE": (REAL32, 5.0),
    "MPC_Z_VEL_MAX_UP": (REAL32, 3.0), "MPC_Z_VEL_MAX_DN": (REAL32, 1.5),
    "MPC_ACC_HOR": (REAL32, 3.0), "MPC_ACC_HOR_MAX": (REAL32, 5.0),
    "MPC_ACC_UP_MAX": (REAL32, 4.0), "MPC_ACC_DOWN_MAX": (REAL32, 3.0),
    "MPC_TILTMAX_AIR": (REAL32, 45.0), "MPC_TILTMAX_LND": (REAL32, 12.0),
    "MPC_MAN_TILT_MAX": (REAL32, 35.0), "MPC_MAN_Y_MAX": (REAL32, 150.0),
    "MPC_VEL_MANUAL": (REAL32, 10.0), "MPC_HOLD_DZ": (REAL32, 0.1),
    "MPC_TKO_SPEED": (REAL32, 1.5), "MPC_LAND_SPEED": (REAL32, 0.7),
    "MPC_LAND_ALT1": (REAL32, 10.0), "MPC_LAND_ALT2": (REAL32, 5.0),
    "MPC_THR_HOVER": (REAL32, 0.5), "MPC_THR_MIN": (REAL32, 0.12), "MPC_THR_MAX": (REAL32, 1.0),
    "MPC_USE_HTE": (INT32, 1), "MPC_POS_MODE": (INT32, 4), "MPC_ALT_MODE": (INT32, 0),
    "MPC_XY_P": (REAL32, 0.95), "MPC_Z_P": (REAL32, 1.0), "MPC_XY_VEL_P_ACC": (REAL32, 1.8),
    "MPC_XY_VEL_I_ACC": (REAL32, 0.4), "MPC_XY_VEL_D_ACC": (REAL32, 0.2),
    "MPC_Z_VEL_P_ACC": (REAL32, 4.0), "MPC_Z_VEL_I_ACC": (REAL32, 2.0),
    "MPC_Z_VEL_D_ACC": (REAL32, 0.0), "MPC_YAWRAUTO_MAX": (REAL32, 45.0),
    # attitude and rate control
    "MC_ROLL_P": (REAL32, 6.5), "MC_PITCH_P": (REAL32, 6.5), "MC_YAW_P": (REAL32, 2.8),
    "MC_YAW_WEIGHT": (REAL32, 0.4), "MC_ROLLRATE_P": (REAL32, 0.15),
    "MC_ROLLRATE_I": (REAL32, 0.2), "MC_ROLLRATE_D": (REAL32, 0.003),
    "MC_ROLLRATE_K": (REAL32, 1.0), "MC_PITCHRATE_P": (REAL32, 0.15),
    "MC_PITCHRATE_I": (REAL32, 0.2), "MC_PITCHRATE_D": (REAL32, 0.003),
    "MC_PITCHRATE_K": (REAL32, 1.0), "MC_YAWRATE_P": (REAL32, 0.2),
    "MC_YAWRATE_I": (REAL32, 0.1), "MC_YAWRATE_D": (REAL32, 0.0), "MC_YAWRATE_K": (REAL32, 1.0),
    "MC_ROLLRATE_MAX": (REAL32, 220.0), "MC_PITCHRATE_MAX": (REAL32, 220.0),
    "MC_YAWRATE_MAX": (REAL32, 200.0), "MC_AIRMODE": (INT32, 0),
    # land detector, battery
    "LNDMC_Z_VEL_MAX": (REAL32, 0.25), "LNDMC_XY_VEL_MAX": (REAL32, 1.5),
    "LNDMC_ALT_MAX": (REAL32, -1.0), "BAT1_N_CELLS": (INT32, 4),
    "BAT1_V_CHARGED": (REAL32, 4.05), "BAT1_V_EMPTY": (REAL32, 3.6),
    "BAT1_CAPACITY": (REAL32, -1.0), "BAT_LOW_THR": (REAL32, 0.15),
    "BAT_CRIT_THR": (REAL32, 0.07), "BAT_EMERGEN_THR": (REAL32, 0.05),
    # simulation-in-hardware vehicle (the stub's airframe)
    "SIH_MASS": (REAL32, 1.0), "SIH_T_MAX": (REAL32, 5.0), "SIH_Q_MAX": (REAL32, 0.1),
    "SIH_L_ROLL": (REAL32, 0.2), "SIH_T_TAU": (REAL32, 0.05), "SIH_KDV": (REAL32, 1.0),
    "SIH_KDW": (REAL32, 0.025),
}

# parameter -> (Autopilot attribute it drives, lowest, highest accepted value)
LIVE = {
    "COM_OF_LOSS_T": ("loss_s", 0.0, 60.0),
    "COM_DISARM_LAND": ("disarm_land_s", 0.0, 60.0),
    "MIS_TAKEOFF_ALT": ("takeoff_alt_param", 0.1, 1000.0),
    "MPC_LAND_SPEED": ("land_speed", 0.1, 20.0),
}
_NAMES = tuple(PX4_PARAMS)
_INDEX = {n: i for i, n in enumerate(_NAMES)}


class ParamStore:
    """Current values of the stub's PX4 parameters (name -> int or float)."""

    def __init__(self, sim, system_id: int):
        """Start values: PX4 defaults, overridden by what the simulation's config models."""
        self.autopilot = sim.autopilot
        cfg = sim.cfg
        ap, v, c = cfg.autopilot, cfg.vehicle, cfg.control
        self.values = {n: d for n, (_, d) in PX4_PARAMS.items()}
        self.values.update({
            "MAV_SYS_ID": system_id, "COM_OF_LOSS_T": ap.offboard_loss_s,
            "COM_DISARM_LAND": ap.disarm_land_s, "COM_DISARM_PRFLT": ap.disarm_preflight_s,
            "COM_FAIL_ACT_T": ap.failsafe_hold_s, "MIS_TAKEOFF_ALT": ap.takeoff_alt_m,
            "MPC_TKO_SPEED": ap.takeoff_speed, "MPC_LAND_SPEED": ap.land_speed,
            "MPC_THR_HOVER": sim.hover, "MPC_XY_VEL_MAX": c.vel_xy_max, "MPC_TILTMAX_AIR": c.tilt_max_deg,
            "MPC_Z_VEL_MAX_UP": c.vel_up_max, "MPC_Z_VEL_MAX_DN": c.vel_down_max, "MC_ROLL_P": c.roll_p, "MC_PITCH_P": c.pitch_p,
            "MC_YAW_P": c.yaw_p, "MC_ROLLRATE_P": c.rate_p[0], "MC_ROLLRATE_I": c.rate_i[0],
            "MC_ROLLRATE_D": c.rate_d[0], "MC_PITCHRATE_P": c.rate_p[1],
            "MC_PITCHRATE_I": c.rate_i[1], "MC_PITCHRATE_D": c.rate_d[1],
            "MC_YAWRATE_P": c.rate_p[2], "MC_YAWRATE_I": c.rate_i[2], "MC_YAWRATE_D": c.rate_d[2],
            "MC_ROLLRATE_MAX": c.roll_rate_max_deg, "MC_PITCHRATE_MAX": c.pitch_rate_max_deg,
            "MC_YAWRATE_MAX": c.yaw_rate_max_deg, "MC_AIRMODE": c.airmode,
            "SIH_MASS": v.mass_kg, "SIH_T_MAX": v.max_thrust_n, "SIH_Q_MAX": v.max_torque_nm,
            "SIH_L_ROLL": v.arm_roll_m, "SIH_T_TAU": v.motor_tau_s, "SIH_KDV": v.drag_linear,
            "SIH_KDW": v.drag_angular, "BAT1_CAPACITY": v.battery_capacity_mah,
            "BAT1_N_CELLS": v.battery_cells,
            # the frame's hover thrust is known, not estimated (PX4: 0 = use MPC_THR_HOVER)
            "MPC_USE_HTE": 0,
        })
        self.gains = ControllerGains(sim)
        self.values.update({n: self.gains.current(n) for n in GAINS})
        self.autopilot.use_params(self.values)

    @property
    def count(self) -> int:
        return len(_NAMES)

    @staticmethod
    def names() -> tuple:
        return _NAMES

    def get(self, name: str):
        """Current value (int for INT32, float for REAL32), or None if unknown."""
        if name not in self.values:
            return None
        ptype = PX4_PARAMS[name][0]
        value = self.values[name]
        if name in LIVE:
            value = getattr(self.autopilot, LIVE[name][0])
        return int(value) if ptype == INT32 else float(value)

    def set_wire(self, name: str, wire_value: float, wire_type: int) -> bool:
        """PARAM_SET: decode ``wire_value`` per ``wire_type`` (bytewise ints) and store it;
        False (value kept) if unknown, NaN, of the wrong type, or out of a live range."""
        if name not in self.values:
            return False
        ptype = PX4_PARAMS[name][0]
        if ptype == INT32:
            if wire_type not in (INT32, 5, 4, 3, 2, 1):   # any integer type, bytewise
                return False
            value = struct.unpack("<i", struct.pack("<f", float(wire_value)))[0]
        else:
            value = float(wire_value)
            if not math.isfinite(value):
                return False
        if name in LIVE:
            attr, lo, hi = LIVE[name]
            if not lo <= value <= hi or (name == "COM_OF_LOSS_T" and value <= 0.0):
                return False
            setattr(self.autopilot, attr, value)
        elif self.gains.handles(name) and not self.gains.apply(name, value):
            return False
        self.values[name] = value
        return True

    def wire(self, name: str):
        """(param_id, wire float, MAV_PARAM_TYPE, count, index) of PARAM_VALUE, or None."""
        value = self.get(name)
        if value is None:
            return None
        ptype = PX4_PARAMS[name][0]
        if ptype == INT32:
            fval = struct.unpack("<f", struct.pack("<i", value))[0]
        else:
            fval = value
        return name.encode(), fval, ptype, len(_NAMES), _INDEX[name]

    def name_at(self, index: int) -> str | None:
        return _NAMES[index] if 0 <= index < len(_NAMES) else None
