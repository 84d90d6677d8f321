"""What the stub says: PX4-like MAVLink messages built from the simulation, stream table.

Every builder returns a pymavlink message object for the server to pack (and sign).  Frames:
LOCAL_POSITION_NED in local NED (m, m/s); ATTITUDE / ATTITUDE_QUATERNION FRD -> NED; ODOMETRY
``frame_id = MAV_FRAME_LOCAL_NED``, ``child_frame_id = MAV_FRAME_BODY_FRD`` with the velocity
in the child frame (as PX4 sends it); GLOBAL_POSITION_INT from home by a flat-earth map.
``time_boot_ms`` / ``time_usec`` are the simulation's time since boot.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from sitl_stub.autopilot import Mode
from mavwire.frames import euler_from_quat
from sitl_stub.fastframes import (HIGHRES_IMU_TAIL, ODOMETRY_TAIL, fast_frames,
                                  highres_imu_head, odometry_values)

__all__ = ["STREAMS", "POSE_STREAMS", "LOCKSTEP_STREAMS", "NAMED_COUNTERS", "Telemetry"]

M = mavlink2
EARTH_RADIUS_M = 6371000.0

# stream name -> MAVLink message id
STREAMS = {
    "heartbeat": M.MAVLINK_MSG_ID_HEARTBEAT,
    "attitude": M.MAVLINK_MSG_ID_ATTITUDE,
    "attitude_quaternion": M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
    "local_position_ned": M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    "odometry": M.MAVLINK_MSG_ID_ODOMETRY,
    "global_position_int": M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    "home_position": M.MAVLINK_MSG_ID_HOME_POSITION,
    "sys_status": M.MAVLINK_MSG_ID_SYS_STATUS,
    "extended_sys_state": M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    "battery_status": M.MAVLINK_MSG_ID_BATTERY_STATUS,
    "attitude_target": M.MAVLINK_MSG_ID_ATTITUDE_TARGET,
    "position_target_local_ned": M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
    "gps_raw_int": M.MAVLINK_MSG_ID_GPS_RAW_INT,
    "vfr_hud": M.MAVLINK_MSG_ID_VFR_HUD,
    "altitude": M.MAVLINK_MSG_ID_ALTITUDE,
    "system_time": M.MAVLINK_MSG_ID_SYSTEM_TIME,
    "highres_imu": M.MAVLINK_MSG_ID_HIGHRES_IMU,
    "estimator_status": M.MAVLINK_MSG_ID_ESTIMATOR_STATUS,
    "counters": M.MAVLINK_MSG_ID_NAMED_VALUE_INT,
}
POSE_STREAMS = ("attitude_quaternion", "local_position_ned", "odometry", "gps_raw_int",
                "vfr_hud", "altitude", "highres_imu")
LOCKSTEP_STREAMS = ("local_position_ned", "odometry")   # a companion ticks on these
# drop counter -> NAMED_VALUE_INT name (10 chars max) of the "counters" stream
NAMED_COUNTERS = {"malformed": "D_MALF", "foreign_target": "D_FOREIGN", "unsigned": "D_UNSIGN",
                  "bad_signature": "D_BADSIG", "replayed": "D_REPLAY", "stale_stream": "D_STALE",
                  "nan_setpoint": "D_NAN",
                  "nonunit_quaternion": "D_NONUNIT", "bad_setpoint": "D_BADSP",
                  "unknown_message": "D_UNKNOWN"}

_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
            | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
            | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | M.MAV_SYS_STATUS_AHRS
            | M.MAV_SYS_STATUS_SENSOR_BATTERY | M.MAV_SYS_STATUS_PREARM_CHECK)
_CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                 | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                 | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                 | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                 | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                 | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                 | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
PX4_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255     # v1.15.0, FIRMWARE_VERSION_TYPE_OFFICIAL

# POSITION_TARGET_LOCAL_NED type_mask bits of (x, y, z), (vx, vy, vz), (afx, afy, afz), yaw
_POS_BITS, _VEL_BITS, _ACC_BITS = (1, 2, 4), (8, 16, 32), (64, 128, 256)
_YAW_BIT, _YAW_RATE_BIT = 1024, 2048
_ATT_IGNORE_RATES, _ATT_IGNORE_ATTITUDE = 7, 128


class Telemetry:
    """Builds the stub's messages for one simulation and one system id."""

    def __init__(self, sim, system_id: int):
        self.sim = sim
        self.sysid = system_id
        ap = sim.cfg.autopilot
        self.lat0 = ap.home_lat_deg
        self.lon0 = ap.home_lon_deg
        self.alt0 = ap.home_alt_m
        self._coslat = math.cos(math.radians(self.lat0))
        self.pose = None      # (pos, vel, q, rates) published this tick (noise/latency applied)
        self.boot_unix_us = 1_700_000_000_000_000   # SYSTEM_TIME epoch of sim time 0 (fixed)
        self.failures: set = set()     # injected FAILURE_UNITs (MAV_CMD_INJECT_FAILURE)

    def sample_pose(self) -> None:
        """Freeze the estimate all pose messages of this tick report."""
        self.pose = self.sim.dyn.measured_state()

    # -- streams ----------------------------------------------------------------------------
    def heartbeat(self):
        ap = self.sim.autopilot
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if ap.mode.startswith("AUTO"):
            base |= M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED
        elif ap.mode == Mode.OFFBOARD:
            base |= M.MAV_MODE_FLAG_GUIDED_ENABLED
        else:
            base |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if ap.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        status = M.MAV_STATE_CRITICAL if ap.failsafe else (
            M.MAV_STATE_ACTIVE if ap.armed else M.MAV_STATE_STANDBY)
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, base,
                                           Mode.custom_mode(ap.mode), status, 3)

    def fast_frames(self, writer) -> dict:
        """name -> callable returning the frame bytes, for the hot streams (``fastframes``)."""
        return fast_frames(self, writer)

    def attitude(self):
        _, _, q, r = self.pose
        roll, pitch, yaw = euler_from_quat(q)
        return M.MAVLink_attitude_message(self.ms(), roll, pitch, yaw, r[0], r[1], r[2])

    def attitude_quaternion(self):
        _, _, q, r = self.pose
        return M.MAVLink_attitude_quaternion_message(self.ms(), q[0], q[1], q[2], q[3], r[0], r[1],
                                                     r[2], [0.0, 0.0, 0.0, 0.0])

    def local_position_ned(self):
        p, v, _, _ = self.pose
        return M.MAVLink_local_position_ned_message(self.ms(), p[0], p[1], p[2], v[0], v[1], v[2])

    def odometry(self):
        """ODOMETRY as PX4 sends it: LOCAL_NED pose, BODY_FRD velocity and rates, unknown
        covariances (same fields as the fast frame, ``fastframes.odometry_values``)."""
        v = odometry_values(self.pose, self.us())
        cov_pose, cov_vel, *tail = ODOMETRY_TAIL
        return M.MAVLink_odometry_message(v[0], tail[0], tail[1], v[1], v[2], v[3], list(v[4:8]),
                                          *v[8:14], cov_pose, cov_vel, *tail[2:])

    def global_position_int(self):
        p, v, q, _ = self.pose
        lat, lon = self.latlon(p[0], p[1])
        hdg = int(round(math.degrees(euler_from_quat(q)[2]) % 360.0 * 100)) % 36000
        return M.MAVLink_global_position_int_message(
            self.ms(), int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round((self.alt0 - p[2]) * 1000)), int(round(-p[2] * 1000)),
            _i16(v[0] * 100), _i16(v[1] * 100), _i16(v[2] * 100), hdg)

    def home_position(self):
        return M.MAVLink_home_position_message(
            int(round(self.lat0 * 1e7)), int(round(self.lon0 * 1e7)), int(round(self.alt0 * 1000)),
            0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self.us())

    def sys_status(self):
        b = self.sim.battery
        mv = int(round(b.cell_voltage() * b.cells * 1000))
        return M.MAVLink_sys_status_message(_SENSORS, _SENSORS, _SENSORS, 100, mv,
                                            int(round(b.current_a * 100)),
                                            int(round(b.remaining * 100)), 0, 0, 0, 0, 0, 0)

    def extended_sys_state(self):
        return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED,
                                                    self.sim.autopilot.landed_state())

    def battery_status(self):
        """BATTERY_STATUS of the drained pack (``battery.py``): cells, current, mAh used."""
        b = self.sim.battery
        cell_mv = int(round(b.cell_voltage() * 1000))
        cells = [cell_mv] * min(b.cells, 10) + [65535] * (10 - min(b.cells, 10))
        return M.MAVLink_battery_status_message(0, M.MAV_BATTERY_FUNCTION_ALL,
                                                M.MAV_BATTERY_TYPE_LIPO, 2500, cells,
                                                int(round(b.current_a * 100)),
                                                int(round(b.consumed_mah)), -1,
                                                int(round(b.remaining * 100)), 0,
                                                _charge_state(b.remaining), [0, 0, 0, 0], 0, 0)

    def attitude_target(self):
        """What the stub's own controllers command (PX4's vehicle_attitude_setpoint): in hold
        modes the position loop's attitude and thrust (the hover thrust when hovering), in
        OFFBOARD the setpoint echo; body rates from the attitude loop."""
        sim = self.sim
        r = sim.direct_rates if sim.direct_rates is not None else sim.rate_sp
        mask = _ATT_IGNORE_ATTITUDE if sim.direct_rates is not None else 0
        return M.MAVLink_attitude_target_message(self.ms(), mask, list(sim.q_sp), float(r[0]),
                                                 float(r[1]), float(r[2]), float(sim.thrust_sp))

    def position_target_local_ned(self):
        """The position loop's setpoint (PX4's trajectory_setpoint); fields it does not use are
        zero with their type_mask bit set (all set while attitude is commanded directly)."""
        target = self.sim.position_target
        pos, vel, acc, yaw = target if target is not None else ((None,) * 3, (None,) * 3,
                                                                (None,) * 3, None)
        mask = _YAW_RATE_BIT
        values = []
        for vec, bits in ((pos, _POS_BITS), (vel or (None,) * 3, _VEL_BITS),
                          (acc or (None,) * 3, _ACC_BITS)):
            for v, bit in zip(vec, bits):
                if v is None:
                    mask |= bit
                values.append(0.0 if v is None else float(v))
        if yaw is None:
            mask |= _YAW_BIT
        return M.MAVLink_position_target_local_ned_message(
            self.ms(), M.MAV_FRAME_LOCAL_NED, mask, *values, 0.0 if yaw is None else float(yaw),
            0.0)

    def gps_raw_int(self):
        return M.MAVLink_gps_raw_int_message(*self.gps_raw_int_values())

    def gps_raw_int_values(self) -> tuple:
        """A 3D fix at the estimate's position (PX4 SITL's simulated GPS: 10 satellites)."""
        p, v, _, _ = self.pose
        lat, lon = self.latlon(p[0], p[1])
        speed = math.hypot(v[0], v[1])
        cog = int(round(math.degrees(math.atan2(v[1], v[0])) % 360.0 * 100)) % 36000
        alt = int(round((self.alt0 - p[2]) * 1000))
        if M.FAILURE_UNIT_SENSOR_GPS in self.failures:     # injected: no fix, no satellites
            return (self.us(), M.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, 65535, 65535, 65535, 65535, 0, 0,
                    0, 0, 0, 0, 0)
        return (self.us(), M.GPS_FIX_TYPE_3D_FIX, int(round(lat * 1e7)), int(round(lon * 1e7)),
                alt, 70, 100, int(round(speed * 100)), cog, 10, alt, 300, 500, 100, 0, 0)

    def vfr_hud(self):
        return M.MAVLink_vfr_hud_message(*self.vfr_hud_values())

    def vfr_hud_values(self) -> tuple:
        p, v, q, _ = self.pose
        hdg = int(round(math.degrees(euler_from_quat(q)[2]))) % 360
        speed = math.hypot(v[0], v[1])
        throttle = int(round(100 * max(0.0, min(1.0, self.sim.thrust_sp))))
        return (speed, speed, hdg, throttle, self.alt0 - p[2], -v[2])

    def altitude(self):
        return M.MAVLink_altitude_message(*self.altitude_values())

    def altitude_values(self) -> tuple:
        p = self.pose[0]
        amsl = self.alt0 - p[2]
        return (self.us(), amsl, amsl, -p[2], -p[2], -p[2], math.nan)

    def system_time(self):
        """Unix time of the simulated clock (sim time since boot after the wall time at 0)."""
        return M.MAVLink_system_time_message(self.boot_unix_us + self.us(), self.ms())

    def highres_imu(self):
        return M.MAVLink_highres_imu_message(*self.highres_imu_values())

    def highres_imu_values(self) -> tuple:
        """All HIGHRES_IMU fields in order (``fastframes.highres_imu_head`` + the constants)."""
        return highres_imu_head(self.pose, self.us(), self.alt0) + HIGHRES_IMU_TAIL

    def estimator_status(self):
        flags = (M.ESTIMATOR_ATTITUDE | M.ESTIMATOR_VELOCITY_HORIZ | M.ESTIMATOR_VELOCITY_VERT
                 | M.ESTIMATOR_POS_HORIZ_REL | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_POS_VERT_ABS
                 | M.ESTIMATOR_PRED_POS_HORIZ_REL | M.ESTIMATOR_PRED_POS_HORIZ_ABS)
        return M.MAVLink_estimator_status_message(self.us(), flags, 0.1, 0.1, 0.1, 0.1, 0.1,
                                                  0.1, 0.3, 0.5)

    # -- on request ---------------------------------------------------------------------------
    def mission_count(self, target_system: int, target_component: int, mission_type: int):
        """MISSION_COUNT of the (empty) mission; the argument list follows the dialect (pymavlink
        2.4.50 has no ``opaque_id``, newer common.xml has)."""
        if "opaque_id" in M.MAVLink_mission_count_message.fieldnames:
            return M.MAVLink_mission_count_message(target_system, target_component, 0,
                                                   mission_type, 0)
        return M.MAVLink_mission_count_message(target_system, target_component, 0, mission_type)

    def autopilot_version(self):
        uid = 0x5354554200000000 + self.sysid
        return M.MAVLink_autopilot_version_message(_CAPABILITIES, PX4_VERSION, 0, 0, 0,
                                                   [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0001, uid,
                                                   [0] * 18)

    def statustext(self, severity: int, text: str):
        return M.MAVLink_statustext_message(severity, text.encode()[:50], 0, 0)

    def named_value_int(self, name: str, value: int):
        return M.MAVLink_named_value_int_message(self.ms(), name.encode()[:10], int(value))

    def timesync(self, ts1: int, target_system: int, target_component: int):
        if "target_system" in M.MAVLink_timesync_message.fieldnames:  # newer common.xml
            return M.MAVLink_timesync_message(self.us() * 1000, ts1, target_system,
                                              target_component)
        return M.MAVLink_timesync_message(self.us() * 1000, ts1)

    def command_ack(self, command: int, result: int, target_system: int, target_component: int):
        return M.MAVLink_command_ack_message(command, result, 255, 0, target_system,
                                             target_component)

    def param_value(self, wire: tuple):
        """PARAM_VALUE from ``ParamStore.wire`` (id, value, type, count, index)."""
        return M.MAVLink_param_value_message(*wire)

    # -- helpers ------------------------------------------------------------------------------
    def ms(self) -> int:
        return int(self.sim.time_s * 1000.0 + 1e-6) & 0xFFFFFFFF

    def us(self) -> int:
        return int(self.sim.time_s * 1e6 + 0.5)

    def latlon(self, north: float, east: float):
        lat = self.lat0 + math.degrees(north / EARTH_RADIUS_M)
        lon = self.lon0 + math.degrees(east / (EARTH_RADIUS_M * self._coslat))
        return lat, lon

    def local_from_global(self, lat_deg: float, lon_deg: float):
        north = math.radians(lat_deg - self.lat0) * EARTH_RADIUS_M
        east = math.radians(lon_deg - self.lon0) * EARTH_RADIUS_M * self._coslat
        return north, east


def _charge_state(remaining: float) -> int:
    """PX4's BAT_LOW_THR / BAT_CRIT_THR / BAT_EMERGEN_THR defaults (0.15, 0.07, 0.05)."""
    if remaining > 0.15:
        return M.MAV_BATTERY_CHARGE_STATE_OK
    if remaining > 0.07:
        return M.MAV_BATTERY_CHARGE_STATE_LOW
    if remaining > 0.05:
        return M.MAV_BATTERY_CHARGE_STATE_CRITICAL
    return M.MAV_BATTERY_CHARGE_STATE_EMERGENCY


def _i16(x: float) -> int:
    return max(-32768, min(32767, int(round(x))))
