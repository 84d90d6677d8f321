"""The PX4 flavour: custom mode numbers (SPEC §9), roles, MPC_THR_HOVER."""

from __future__ import annotations

from companion.mavlink_io.px4_modes import decode_px4_mode, encode_px4_mode

__all__ = ["Px4"]

_ROLE_MODES = {"external": "OFFBOARD", "hold": "AUTO.LOITER", "land": "AUTO.LAND",
               "takeoff": "AUTO.TAKEOFF"}
_MODE_ROLES = {mode: role for role, mode in _ROLE_MODES.items()}
#: MAVSDK's FlightMode names (its PX4 view) -> PX4 mode names
_MAVSDK_MODES = {"READY": "AUTO.READY", "TAKEOFF": "AUTO.TAKEOFF", "HOLD": "AUTO.LOITER",
                 "MISSION": "AUTO.MISSION", "RETURN_TO_LAUNCH": "AUTO.RTL", "LAND": "AUTO.LAND",
                 "OFFBOARD": "OFFBOARD", "FOLLOW_ME": "AUTO.FOLLOW_TARGET", "MANUAL": "MANUAL",
                 "ALTCTL": "ALTCTL", "POSCTL": "POSCTL", "ACRO": "ACRO",
                 "STABILIZED": "STABILIZED", "RATTITUDE": "RATTITUDE"}


class Px4:
    """PX4: OFFBOARD is external control, AUTO.LOITER hold; hover thrust in MPC_THR_HOVER."""

    name = "px4"
    hover_thrust_param = "MPC_THR_HOVER"
    takeoff_altitude_param = "MIS_TAKEOFF_ALT"
    #: the vehicle's limits (``companion.follower.limits.VehicleLimits`` field -> parameter)
    limit_params = {"xy_speed_max": "MPC_XY_VEL_MAX", "horizontal_acceleration": "MPC_ACC_HOR",
                    "tilt_max_deg": "MPC_TILTMAX_AIR", "up_speed_max": "MPC_Z_VEL_MAX_UP",
                    "down_speed_max": "MPC_Z_VEL_MAX_DN"}

    def encode_mode(self, mode: str) -> tuple[int, int]:
        return encode_px4_mode(mode)

    def decode_mode(self, custom_mode: int) -> str:
        return decode_px4_mode(custom_mode)

    def mode_for(self, role: str) -> str:
        try:
            return _ROLE_MODES[role]
        except KeyError:
            raise ValueError(f"PX4 has no mode for role {role!r} (roles: {', '.join(_ROLE_MODES)})") from None

    def role_of(self, mode: str) -> str:
        if mode == "UNKNOWN":
            return "unknown"
        return _MODE_ROLES.get(mode, "other")

    def mode_from_mavsdk(self, flight_mode_name: str) -> str:
        return _MAVSDK_MODES.get(flight_mode_name, "UNKNOWN")
