"""Typed configuration: defaults are the thesis's values, YAML overrides them.

Every tunable of the companion lives in one of the frozen dataclasses below. ``load_config``
reads a YAML file whose keys are all optional; an unknown key, a value of the wrong type or a
value outside its range is a ``ConfigError`` that names the key (``planner.method``, ...).

Each section is its own dataclass so that a module only sees the settings it uses. Ranges are
declared next to the field with ``field(metadata={"range": (lo, hi)})`` or ``{"choices": ...}``.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mavwire.typed_config import CONFIG_YAML_LIMITS, ConfigError
from mavwire.typed_config import from_dict as _from_dict
from mavwire.typed_config import value_range as _rng
from companion.maps.limits import MapLimits
from mavwire.yamlsafe import load_yaml_file
from companion.planner.settings import PLANNER_METHODS, PlannerConfig
from companion.sensor.settings import SensorConfig
from companion.fleet.settings import FleetConfig

__all__ = [
    "ConfigError",
    "PLANNER_METHODS",
    "PlannerConfig",
    "SensorConfig",
    "FollowerConfig",
    "MissionConfig",
    "EnvelopeConfig",
    "VehicleConfig",
    "LinkConfig",
    "CompanionConfig",
    "FleetConfig",
    "load_config",
    "load_config_dict",
    "from_dict",
]


def _pos(hi: float | None) -> dict:
    """A value that must be above 0 (0 would fail in the air) and at most ``hi``."""
    return {"range": (0.0, hi), "above_min": True}


@dataclass(frozen=True)
class FollowerConfig:
    """§3.3.2–3.3.4 settings (SPEC §6–8).

    The thesis's parameters keep the thesis's values. The fields after ``yaw_deg`` are our
    additions (SPEC §7 leaves them open); ``FollowerConfig.thesis_law()`` switches every one of
    them off and gives the plain law of eq. 3.36 with the speed profile of eq. 3.31.
    """

    v_des: float = field(default=0.7, metadata=_pos(50.0))
    sigmoid_c: float = 2.0
    curvature_gain: float = field(default=0.0, metadata=_rng(0.0, None))
    kp: tuple[float, float, float] = (5.5, 5.5, 4.5)
    ki: tuple[float, float, float] = (0.5, 0.5, 0.75)
    kv: tuple[float, float, float] = (2.0, 2.0, 1.0)
    max_acceleration: float = field(default=3.0, metadata=_pos(100.0))
    max_tilt_deg: float = field(default=35.0, metadata=_rng(0.0, 89.0))
    thrust_min: float = field(default=0.05, metadata=_rng(0.0, 1.0))
    thrust_max: float = field(default=0.95, metadata=_rng(0.0, 1.0))
    yaw_deg: float = 0.0
    # "thesis": eq. 3.36 as written; "compensated": the same gains, plus a model of the inner
    # loop (delay + first-order lag) used to predict the state and lead the command.
    law: Literal["thesis", "compensated"] = "compensated"
    inner_loop_tau_s: float = field(default=0.1, metadata=_rng(0.0, 2.0))  # tilt / direction
    thrust_tau_s: float = field(default=0.05, metadata=_rng(0.0, 2.0))  # thrust magnitude
    command_delay_s: float = field(default=0.02, metadata=_rng(0.0, 1.0))
    # Speed-profile limits (0 disables each): lateral acceleration on curves, target start
    # acceleration from rest, braking (to stop on the end of the path and to slow down before
    # tighter curves ahead).
    max_lateral_acceleration: float = field(default=2.5, metadata=_rng(0.0, None))
    start_acceleration: float = field(default=1.5, metadata=_rng(0.0, None))
    braking_deceleration: float = field(default=1.0, metadata=_rng(0.0, None))
    max_gamma_step: float = field(default=1.0, metadata=_rng(0.0, None))  # segments per tick
    integral_limit: float = field(default=2.0, metadata=_rng(0.0, None))  # m s, per axis
    # Limit of the relative closing speed (Kp/Kv) e_p far from the path, m/s (0 = off).
    approach_speed: float = field(default=1.0, metadata=_rng(0.0, None))
    # In-flight hover-thrust estimator (one-state Kalman filter).
    hover_estimator: bool = True
    hover_initial_std: float = field(default=0.1, metadata=_rng(0.0, 1.0))
    hover_process_noise: float = field(default=0.03, metadata=_rng(0.0, None))
    hover_accel_noise: float = field(default=0.5, metadata=_rng(0.0, None))
    # In-flight linear-drag estimator (1/s), fed forward by the compensated law.
    drag_estimator: bool = True
    drag_initial: float = field(default=0.0, metadata=_rng(0.0, 3.0))
    drag_process_noise: float = field(default=0.05, metadata=_rng(0.0, None))
    drag_accel_noise: float = field(default=0.5, metadata=_rng(0.0, None))
    # Both estimators see accelerations averaged over this window (velocity differences are
    # noisy at the control rate); 0 updates them every tick.
    estimator_window_s: float = field(default=0.1, metadata=_rng(0.0, 5.0))
    # In-flight identification of the inner loop (attitude lag, thrust lag, delay) used by the
    # compensated law once confident; off (default): the three values above stay fixed. Off by
    # default because `companion bench vehicles` measured it worse on the stub's six airframes
    # (worst RMSE 0.048 m against 0.019 m with the fixed model and the vehicle's hover thrust).
    identify: bool = False

    @classmethod
    def thesis_law(cls, **overrides: Any) -> "FollowerConfig":
        """The thesis as written: eq. 3.36, no speed limits, no hover estimator."""
        base = dict(
            law="thesis",
            max_lateral_acceleration=0.0,
            start_acceleration=0.0,
            braking_deceleration=0.0,
            approach_speed=0.0,
            hover_estimator=False,
            drag_estimator=False,
            identify=False,
        )
        base.update(overrides)
        return cls(**base)


@dataclass(frozen=True)
class EnvelopeConfig:
    """Where the vehicle may be (issue 11); beyond a limit is a failsafe (hold, land, exit 1).
    Path limits (off the follower's target) count after the blend and a first convergence;
    the geofence is the map bounds + margin; the ceiling mission.altitude_m + margin."""

    vertical_m: float = field(default=1.0, metadata=_rng(0.0, None))
    horizontal_m: float = field(default=3.0, metadata=_rng(0.0, None))
    converged_m: float = field(default=0.3, metadata=_rng(0.0, None))
    geofence_margin_m: float = field(default=5.0, metadata=_rng(0.0, None))
    ceiling_margin_m: float = field(default=1.5, metadata=_rng(-500.0, None))  # < 0: tests only


@dataclass(frozen=True)
class MissionConfig:
    """What the flight does and when it ends."""

    altitude_m: float = field(default=1.0, metadata=_rng(0.05, 500.0))
    duration_s: float = field(default=120.0, metadata=_pos(86_400.0))
    start_mode: Literal["takeoff", "airborne"] = "takeoff"
    # End the survey early once the trajectory score (fraction of the map's mass) reaches it; 0: off.
    target_score: float = field(default=0.0, metadata=_rng(0.0, 1.0))
    # How often the flown position is handed to the planner (coverage) and the estimator.
    observe_period_s: float = field(default=0.1, metadata=_rng(0.0, 60.0))
    map_poll_period_s: float = field(default=0.5, metadata=_rng(0.01, 3600.0))
    # --estimator: the simulated estimator publishes a new map this often (vehicle seconds).
    estimator_period_s: float = field(default=5.0, metadata=_pos(3600.0))
    # The survey starts once the vehicle hovers within this distance of the start point.
    start_tolerance_m: float = field(default=0.1, metadata=_rng(0.0, None))
    transit_timeout_s: float = field(default=120.0, metadata=_pos(86_400.0))  # vehicle seconds
    # Phase timeouts, wall seconds.
    takeoff_timeout_s: float = field(default=30.0, metadata=_pos(3600.0))
    # A georeferenced map without --home is placed from the vehicle's HOME_POSITION (or
    # GLOBAL_POSITION_INT) in the connect phase; none within this many seconds stops the mission.
    home_timeout_s: float = field(default=10.0, metadata=_pos(3600.0))
    # The vehicle's limits (PX4 MPC_XY_VEL_MAX, MPC_ACC_HOR, MPC_TILTMAX_AIR, MPC_Z_VEL_MAX_*)
    # are read at connect and cap the follower's settings (false: the config's values stand).
    read_vehicle_limits: bool = True
    land_timeout_s: float = field(default=60.0, metadata=_pos(3600.0))
    disarm_timeout_s: float = field(default=5.0, metadata=_pos(3600.0))
    # After a failsafe hold, how long to wait for the link before giving up on landing.
    recovery_timeout_s: float = field(default=5.0, metadata=_pos(3600.0))
    # Vehicle seconds: blend from the autopilot's last command to the follower's; mean
    # ATTITUDE_TARGET thrust in hover before the hand-over (else MPC_THR_HOVER, else config).
    handover_blend_s: float = field(default=1.0, metadata=_rng(0.0, 10.0))
    hover_sample_s: float = field(default=0.5, metadata=_rng(0.0, 10.0))
    planner_buffer: int = field(default=4, metadata=_rng(1, 100))  # waypoints computed ahead
    envelope: EnvelopeConfig = field(default_factory=EnvelopeConfig)


@dataclass(frozen=True)
class VehicleConfig:
    """What the companion assumes about the airframe (PX4 SIH quadx by default, SPEC §9)."""

    mass_kg: float = field(default=1.0, metadata=_pos(1000.0))
    hover_thrust: float = field(default=0.49, metadata=_pos(1.0))


@dataclass(frozen=True)
class LinkConfig:
    """MAVLink link settings."""

    backend: Literal["pymavlink", "mavsdk"] = "pymavlink"
    heartbeat_timeout_s: float = field(default=3.0, metadata=_pos(600.0))
    # 0.25 s: with the watchdog polling every 10 ms a blackout is caught within 0.3 s of wall time.
    pose_timeout_s: float = field(default=0.25, metadata=_rng(0.01, 60.0))
    command_timeout_s: float = field(default=1.0, metadata=_pos(600.0))
    command_retries: int = field(default=3, metadata=_rng(0, 100))
    # A command acked MAV_RESULT_IN_PROGRESS gets this long for its final ack.
    command_in_progress_timeout_s: float = field(default=10.0, metadata=_pos(3600.0))
    connect_timeout_s: float = field(default=10.0, metadata=_pos(3600.0))
    # Unsigned link: the autopilot sent this many HEARTBEATs within the window (wall s).
    discovery_heartbeats: int = field(default=3, metadata=_rng(1, 100))
    discovery_window_s: float = field(default=3.0, metadata=_rng(0.1, 60.0))
    # Our MAVLink identity: an onboard computer (MAV_COMP_ID_ONBOARD_COMPUTER = 191).
    system_id: int = field(default=1, metadata=_rng(1, 255))
    component_id: int = field(default=191, metadata=_rng(1, 255))
    target_system: int = field(default=0, metadata=_rng(0, 255))  # 0: any autopilot; else only this id
    heartbeat_rate_hz: float = field(default=1.0, metadata=_rng(0.1, 50.0))
    # LOCAL_POSITION_NED / ATTITUDE_QUATERNION (or ODOMETRY) rate asked with SET_MESSAGE_INTERVAL.
    pose_rate_hz: float = field(default=50.0, metadata=_rng(1.0, 1000.0))
    status_rate_hz: float = field(default=2.0, metadata=_rng(0.1, 50.0))
    pose_source: Literal["local_position", "odometry"] = "local_position"
    dialect: Literal["common", "ardupilotmega"] = "common"
    # MAVLink 2 signing: a 32-byte key (raw or hex) from a file or an environment variable.
    signing_key_file: str | None = None
    signing_key_env: str | None = None
    signing_link_id: int = field(default=0, metadata=_rng(0, 255))


@dataclass(frozen=True)
class CompanionConfig:
    """The whole companion configuration, one section per concern."""

    mission: MissionConfig = field(default_factory=MissionConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    link: LinkConfig = field(default_factory=LinkConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)  # the onboard sensor (companion.sensor)
    maps: MapLimits = field(default_factory=MapLimits)  # limits on every map read (companion.maps.limits)
    fleet: FleetConfig = field(default_factory=FleetConfig)  # issue 18: a member of a fleet (companion.fleet)


def _check_consistency(obj: Any, prefix: str) -> None:
    if isinstance(obj, FollowerConfig) and obj.thrust_min >= obj.thrust_max:
        raise ConfigError(f"{prefix}thrust_min: must be below thrust_max")
    if isinstance(obj, SensorConfig) and obj.min_altitude_m > obj.max_altitude_m:
        raise ConfigError(f"{prefix}min_altitude_m: must be at most max_altitude_m")


def from_dict(cls: type, data: typing.Mapping[str, Any], prefix: str = "") -> Any:
    """``mavwire.typed_config.from_dict`` with the companion's cross-field checks."""
    return _from_dict(cls, data, prefix, check=_check_consistency)


def load_config_dict(path: str | Path) -> dict:
    """The sections of a companion YAML config, read with the bounded loader and validated
    (``ConfigError`` naming the file and the key); an empty file is ``{}``."""
    path = Path(path)
    data, _ = load_yaml_file(path, str(path), CONFIG_YAML_LIMITS, ConfigError, kind="config")
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    try:
        from_dict(CompanionConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return data


def load_config(path: str | Path | None = None) -> CompanionConfig:
    """Read a companion YAML config; ``None`` gives the defaults (thesis values)."""
    if path is None:
        return CompanionConfig()
    return from_dict(CompanionConfig, load_config_dict(path))
