"""Typed settings of the SITL stub: vehicle, PX4-like controllers, autopilot, telemetry, noise.

Defaults are PX4's: the vehicle is the ``sihsim_quadx`` airframe (SIH_* parameters, SPEC §9),
the gains are the PX4 defaults of ``mc_att_control`` / ``mc_rate_control`` / ``mc_pos_control``,
the autopilot timings are ``commander``'s (COM_OF_LOSS_T, COM_DISARM_LAND, ...).  A YAML file
(``configs/vehicle.yaml``) overrides any key; an unknown key, a wrong type or an out-of-range
value is a ``ConfigError`` naming the key (the companion's typed-config machinery is reused).

Units: SI (kg, m, s, N, N m, rad/s inside); angles in the YAML are degrees (``*_deg``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mavwire.typed_config import ConfigError, from_dict, load_config_file
from mavwire.typed_config import value_range as _rng

__all__ = [
    "offset_home",
    "ConfigError",
    "VehicleParams",
    "ControlParams",
    "AutopilotParams",
    "TelemetryRates",
    "Disturbances",
    "SimConfig",
    "load_sim_config",
]


@dataclass(frozen=True)
class VehicleParams:
    """Rigid body and rotors (PX4 SIH quadx defaults; frames: body forward-right-down)."""

    mass_kg: float = field(default=1.0, metadata=_rng(0.05, 100.0))          # SIH_MASS
    inertia_kgm2: tuple[float, float, float] = (0.025, 0.025, 0.030)         # SIH_IXX/IYY/IZZ
    max_thrust_n: float = field(default=5.0, metadata=_rng(0.01, 1000.0))    # SIH_T_MAX, per motor
    max_torque_nm: float = field(default=0.1, metadata=_rng(0.0, 100.0))     # SIH_Q_MAX, per motor
    arm_roll_m: float = field(default=0.2, metadata=_rng(0.01, 10.0))        # SIH_L_ROLL
    arm_pitch_m: float = field(default=0.2, metadata=_rng(0.01, 10.0))       # SIH_L_PITCH
    motor_tau_s: float = field(default=0.05, metadata=_rng(0.001, 10.0))     # SIH_T_TAU
    drag_linear: float = field(default=1.0, metadata=_rng(0.0, 100.0))       # SIH_KDV, N/(m/s)
    drag_angular: float = field(default=0.025, metadata=_rng(0.0, 100.0))    # SIH_KDW, N m/(rad/s)
    gravity: float = field(default=9.81, metadata=_rng(0.0, 100.0))
    leg_height_m: float = field(default=0.05, metadata=_rng(0.0, 5.0))       # body centre above ground
    physics_rate_hz: float = field(default=250.0, metadata=_rng(50.0, 10000.0))
    battery_capacity_mah: float = field(default=5000.0, metadata=_rng(1.0, 1e6))  # BAT1_CAPACITY
    battery_cells: int = field(default=4, metadata=_rng(1, 14))                 # BAT1_N_CELLS
    battery_full_current_a: float = field(default=40.0, metadata=_rng(0.0, 1000.0))  # 4 motors at 1


@dataclass(frozen=True)
class ControlParams:
    """PX4 default gains: MC_*_P, MC_*RATE_*, MPC_* (angles in degrees)."""

    attitude_rate_hz: float = field(default=250.0, metadata=_rng(10.0, 10000.0))
    roll_p: float = 6.5                      # MC_ROLL_P
    pitch_p: float = 6.5                     # MC_PITCH_P
    yaw_p: float = 2.8                       # MC_YAW_P
    yaw_weight: float = field(default=0.4, metadata=_rng(0.0, 1.0))     # MC_YAW_WEIGHT
    roll_rate_max_deg: float = 220.0         # MC_ROLLRATE_MAX
    pitch_rate_max_deg: float = 220.0        # MC_PITCHRATE_MAX
    yaw_rate_max_deg: float = 200.0          # MC_YAWRATE_MAX
    rate_p: tuple[float, float, float] = (0.15, 0.15, 0.2)     # MC_ROLLRATE_P, PITCH, YAW
    rate_i: tuple[float, float, float] = (0.2, 0.2, 0.1)       # MC_*RATE_I
    rate_d: tuple[float, float, float] = (0.003, 0.003, 0.0)   # MC_*RATE_D
    rate_int_lim: tuple[float, float, float] = (0.3, 0.3, 0.3)  # MC_*_INT_LIM
    airmode: int = field(default=0, metadata=_rng(0, 1))   # MC_AIRMODE: 0 off, 1 roll/pitch
    dgyro_cutoff_hz: float = field(default=30.0, metadata=_rng(1.0, 1000.0))  # IMU_DGYRO_CUTOFF
    pos_p: tuple[float, float] = (0.95, 1.0)                  # MPC_XY_P, MPC_Z_P
    vel_p: tuple[float, float] = (1.8, 4.0)                   # MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC
    vel_i: tuple[float, float] = (0.4, 2.0)                   # MPC_XY_VEL_I_ACC, MPC_Z_VEL_I_ACC
    vel_d: tuple[float, float] = (0.2, 0.0)                   # MPC_XY_VEL_D_ACC, MPC_Z_VEL_D_ACC
    vel_xy_max: float = 12.0                                  # MPC_XY_VEL_MAX
    acc_hor: float = field(default=3.0, metadata=_rng(0.1, 100.0))  # MPC_ACC_HOR (auto modes)
    vel_up_max: float = 3.0                                   # MPC_Z_VEL_MAX_UP
    vel_down_max: float = 1.5                                 # MPC_Z_VEL_MAX_DN
    tilt_max_deg: float = field(default=45.0, metadata=_rng(1.0, 89.0))  # MPC_TILTMAX_AIR
    thrust_min: float = field(default=0.12, metadata=_rng(0.0, 1.0))     # MPC_THR_MIN
    thrust_max: float = field(default=1.0, metadata=_rng(0.0, 1.0))      # MPC_THR_MAX
    hover_thrust: float | None = None        # MPC_THR_HOVER; None: from the vehicle (m g / 4 T_max)


@dataclass(frozen=True)
class AutopilotParams:
    """Commander and navigator timings/limits."""

    offboard_loss_s: float = field(default=1.0, metadata=_rng(0.0, 60.0))     # COM_OF_LOSS_T
    failsafe_hold_s: float = field(default=5.0, metadata=_rng(0.0, 600.0))    # COM_FAIL_ACT_T
    disarm_land_s: float = field(default=2.0, metadata=_rng(0.0, 60.0))       # COM_DISARM_LAND
    disarm_preflight_s: float = field(default=10.0, metadata=_rng(0.0, 600.0))  # COM_DISARM_PRFLT
    takeoff_alt_m: float = field(default=2.5, metadata=_rng(0.1, 1000.0))     # MIS_TAKEOFF_ALT
    takeoff_speed: float = field(default=1.5, metadata=_rng(0.1, 20.0))       # MPC_TKO_SPEED
    land_speed: float = field(default=0.7, metadata=_rng(0.1, 20.0))          # MPC_LAND_SPEED
    home_lat_deg: float = field(default=47.397742, metadata=_rng(-90.0, 90.0))
    home_lon_deg: float = field(default=8.545594, metadata=_rng(-180.0, 180.0))
    home_alt_m: float = field(default=488.0, metadata=_rng(-1000.0, 10000.0))


@dataclass(frozen=True)
class TelemetryRates:
    """Default stream rates in Hz (0 = off); SET_MESSAGE_INTERVAL changes them at run time."""

    heartbeat: float = field(default=1.0, metadata=_rng(0.0, 1000.0))
    attitude: float = field(default=20.0, metadata=_rng(0.0, 1000.0))
    attitude_quaternion: float = field(default=50.0, metadata=_rng(0.0, 1000.0))
    local_position_ned: float = field(default=50.0, metadata=_rng(0.0, 1000.0))
    odometry: float = field(default=30.0, metadata=_rng(0.0, 1000.0))        # PX4 onboard: 30
    highres_imu: float = field(default=50.0, metadata=_rng(0.0, 1000.0))     # PX4 onboard: 50
    global_position_int: float = field(default=10.0, metadata=_rng(0.0, 1000.0))
    home_position: float = field(default=0.5, metadata=_rng(0.0, 1000.0))
    sys_status: float = field(default=2.0, metadata=_rng(0.0, 1000.0))
    extended_sys_state: float = field(default=2.0, metadata=_rng(0.0, 1000.0))
    battery_status: float = field(default=1.0, metadata=_rng(0.0, 1000.0))
    attitude_target: float = field(default=10.0, metadata=_rng(0.0, 1000.0))  # PX4 onboard: 10
    position_target_local_ned: float = field(default=10.0, metadata=_rng(0.0, 1000.0))
    # PX4 normal-link rates (the onboard link sends these faster; raise them with
    # SET_MESSAGE_INTERVAL): more messages per pose would slow lockstep
    gps_raw_int: float = field(default=1.0, metadata=_rng(0.0, 1000.0))
    vfr_hud: float = field(default=4.0, metadata=_rng(0.0, 1000.0))
    altitude: float = field(default=1.0, metadata=_rng(0.0, 1000.0))
    system_time: float = field(default=1.0, metadata=_rng(0.0, 1000.0))
    estimator_status: float = field(default=0.5, metadata=_rng(0.0, 1000.0))
    counters: float = field(default=0.2, metadata=_rng(0.0, 1000.0))  # NAMED_VALUE_INT drop counters


@dataclass(frozen=True)
class Disturbances:
    """Off-by-default imperfections (all zero = the ideal vehicle)."""

    seed: int = 0
    pose_noise_pos_m: float = field(default=0.0, metadata=_rng(0.0, 10.0))     # 1-sigma
    pose_noise_vel_mps: float = field(default=0.0, metadata=_rng(0.0, 10.0))
    pose_noise_att_deg: float = field(default=0.0, metadata=_rng(0.0, 45.0))
    pose_latency_s: float = field(default=0.0, metadata=_rng(0.0, 1.0))
    wind_mean_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)   # steady wind, m/s NED
    wind_gust_std: float = field(default=0.0, metadata=_rng(0.0, 30.0))    # Dryden sigma, m/s
    wind_gust_scale_m: tuple[float, float, float] = (200.0, 200.0, 50.0)   # L_u, L_v, L_w (m)
    wind_gust_airspeed_min: float = field(default=1.0, metadata=_rng(0.1, 100.0))  # m/s
    mass_error: float = field(default=0.0, metadata=_rng(-0.5, 0.5))      # true = nominal*(1+e)


@dataclass(frozen=True)
class SimConfig:
    """Everything the stub reads from ``configs/vehicle.yaml``."""

    vehicle: VehicleParams = field(default_factory=VehicleParams)
    control: ControlParams = field(default_factory=ControlParams)
    autopilot: AutopilotParams = field(default_factory=AutopilotParams)
    telemetry: TelemetryRates = field(default_factory=TelemetryRates)
    disturbances: Disturbances = field(default_factory=Disturbances)
    lockstep_timeout_s: float = field(default=0.1, metadata=_rng(0.001, 60.0))


def sim_config_from_dict(data: dict[str, Any]) -> SimConfig:
    """Build a ``SimConfig`` from a nested mapping, naming a bad key in the error."""
    cfg = from_dict(SimConfig, data)
    for name, value in zip("uvw", cfg.disturbances.wind_gust_scale_m):
        if not value > 0.0:
            raise ConfigError(f"disturbances.wind_gust_scale_m: L_{name} must be positive, "
                              f"got {value}")
    for name, value in zip("ned", cfg.disturbances.wind_mean_ned):
        if not abs(value) <= 100.0:
            raise ConfigError(f"disturbances.wind_mean_ned: {name} must be within +-100 m/s, "
                              f"got {value}")
    for name, value in zip("xyz", cfg.vehicle.inertia_kgm2):
        if not value > 0.0:
            raise ConfigError(f"vehicle.inertia_kgm2: {name} must be positive, got {value}")
    if cfg.control.hover_thrust is not None and not 0.0 < cfg.control.hover_thrust < 1.0:
        raise ConfigError("control.hover_thrust: must be within (0, 1)")
    hover = cfg.vehicle.mass_kg * cfg.vehicle.gravity / (4.0 * cfg.vehicle.max_thrust_n)
    if hover >= 0.95:
        raise ConfigError(f"vehicle.max_thrust_n: too small to hover (hover thrust {hover:.2f})")
    if cfg.control.thrust_min >= cfg.control.thrust_max:
        raise ConfigError("control.thrust_min: must be below control.thrust_max")
    return cfg


def _merge(base: dict, top: dict) -> dict:
    """``top`` over ``base``, section by section (a section's keys merge, values replace)."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def load_sim_config(path: str | Path | None = None, *, airframe: str | None = None,
                    vehicle: str | Path | None = None,
                    overrides: dict | None = None) -> SimConfig:
    """The stub's config: defaults (PX4 SIH quadx) <- airframe (a shipped ``airframe`` name or
    a ``vehicle`` YAML file) <- the YAML config at ``path`` <- ``overrides`` (CLI flags)."""
    from sitl_stub.airframes import load_airframe, read_vehicle_file
    if airframe is not None and vehicle is not None:
        raise ConfigError("--airframe and --vehicle: give one of them, not both")
    data: dict = {}
    where = "config"
    if airframe is not None:
        data = load_airframe(airframe).sections
        where = f"airframe {airframe}"
    elif vehicle is not None:
        data = read_vehicle_file(vehicle).sections
        where = str(vehicle)
    if path is not None:
        path = Path(path)
        data = _merge(data, load_config_file(path, dict))
        where = str(path)
    if overrides:
        data = _merge(data, overrides)
    if not data:
        return SimConfig()
    try:
        return sim_config_from_dict(data)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from exc


def offset_home(cfg: SimConfig, north_m: float, east_m: float) -> SimConfig:
    """``cfg`` with its home moved ``north_m``, ``east_m`` from the configured one (the spherical
    earth of the stub's GLOBAL_POSITION_INT), as PX4's multi-vehicle SITL spawns instances apart:
    the instance's local NED origin is its own home."""
    import dataclasses
    import math

    from sitl_stub.telemetry import EARTH_RADIUS_M

    ap = cfg.autopilot
    lat = ap.home_lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = ap.home_lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(ap.home_lat_deg))))
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise ConfigError(f"--home-offset {north_m:g},{east_m:g}: the home leaves the globe ({lat:.6f}, {lon:.6f})")
    return dataclasses.replace(cfg, autopilot=dataclasses.replace(ap, home_lat_deg=lat, home_lon_deg=lon))
