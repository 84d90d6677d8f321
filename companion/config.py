"""Typed configuration: defaults are the thesis's values, YAML overrides them.

Every tunable of the companion lives in one of the frozen dataclasses below. ``load_config``
reads a YAML file whose keys are all optional; an unknown key, a value of the wrong type or a
value outside its range is a ``ConfigError`` that names the key (``planner.method``, ...).

Each section is its own dataclass so that a module only sees the settings it uses. Ranges are
declared next to the field with ``field(metadata={"range": (lo, hi)})`` or ``{"choices": ...}``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from companion.errors import InputError

__all__ = [
    "ConfigError",
    "PlannerConfig",
    "FollowerConfig",
    "MissionConfig",
    "EnvelopeConfig",
    "VehicleConfig",
    "LinkConfig",
    "CompanionConfig",
    "load_config",
    "from_dict",
]

PLANNER_METHODS = ("Adaptive", "A+GD", "A+HB", "A+NE", "A+TM", "A+TRN")  # companion.planner.hybrid.METHODS


class ConfigError(InputError):
    """A configuration value is missing, unknown, of the wrong type or out of range."""


def _rng(lo: float | None, hi: float | None) -> dict:
    return {"range": (lo, hi)}


@dataclass(frozen=True)
class PlannerConfig:
    """Chapter 2 and §3.3.1 settings (SPEC §3–5)."""

    mode: Literal["coverage", "thesis"] = "coverage"
    method: str = field(default="A+HB", metadata={"choices": PLANNER_METHODS})
    adaptive_local: bool = True
    tol: float = field(default=1e-4, metadata=_rng(0.0, None))
    max_iter: int = field(default=2000, metadata=_rng(1, None))
    # Adaptive step (Almeida & Silva, eq. 2.13).
    adaptive_a0: float = field(default=0.5, metadata=_rng(0.0, None))
    adaptive_up: float = field(default=1.05, metadata=_rng(1.0, None))
    adaptive_down: float = field(default=0.8, metadata=_rng(0.0, 1.0))
    # Supervisor second-difference step on a continuous map (SPEC §4); grids use their cell.
    second_difference_step: float = field(default=0.1, metadata=_rng(0.0, None))
    # Waypoint state machine (SPEC §5).
    stall_distance_m: float = field(default=0.05, metadata=_rng(0.0, None))
    fit_half_width_cells: int = field(default=5, metadata=_rng(1, None))
    fit_cell_m: float = field(default=0.1, metadata=_rng(0.0, None))
    spiral_speed: float = field(default=1.0, metadata=_rng(0.0, None))  # V_CLV
    spiral_radius_step_m: float = field(default=2.0, metadata=_rng(0.0, None))  # Dr
    exit_angle_deg: float = field(default=90.0, metadata=_rng(0.0, 180.0))
    exit_ratio: float = field(default=0.1, metadata=_rng(0.0, 1.0))
    sensor_radius_m: float = field(default=1.0, metadata=_rng(0.0, None))
    # Waypoint spacing for flight (our choice, not the thesis's): an optimizer jump longer
    # than this is split into evenly spaced waypoints (0 = emit the raw iterates); iterates
    # closer than stall_distance_m to the last waypoint are not emitted.
    waypoint_spacing_m: float = field(default=1.0, metadata=_rng(0.0, None))
    # Optimizer iterations tried per next_waypoint() call before emitting the iterate anyway.
    max_steps_per_waypoint: int = field(default=50, metadata=_rng(1, None))
    # Coverage mode only: an optimizer step longer than this is cut to it (halved further until
    # the residual increases) and the optimizer restarts there (0 = off). The residual map's
    # covered edges are steeper than the map's own peaks, so Table 2.1 steps (tuned to the
    # map's L) could throw an iterate across the map.
    max_step_m: float = field(default=4.0, metadata=_rng(0.0, None))
    # Coverage mode only: a spiral also ends where h < this times the highest residual left
    # among the map's candidate points (0 = only the thesis's exits).
    coverage_exit_ratio: float = field(default=0.15, metadata=_rng(0.0, 1.0))
    # Coverage mode's optimizer (``method`` is the thesis mode's). Trust-region Newton accepts
    # only steps that increase h_res, so the residual's steep covered edges cannot throw it.
    coverage_method: str = field(
        default="A+TRN", metadata={"choices": ("Adaptive", "A+GD", "A+HB", "A+NE", "A+TM", "A+TRN")}
    )
    # Coverage mode only: the spiral. "stadium" (default): rings 2 r apart in every direction
    # (the sensor's swath) around a core segment along the fitted major axis, of half-length
    # coverage_stadium_scale * (s1 - s2) (the fitted peak's spreads), at most the cap; "clv":
    # the thesis's elliptic CLV spiral (eq. 3.24, a * b = 1, Dr), whose rings are Dr * a apart
    # along the major axis (gaps) and Dr * b along the minor one (overlap).
    coverage_spiral: Literal["stadium", "clv"] = "stadium"
    coverage_stadium_scale: float = field(default=1.0, metadata=_rng(0.0, None))
    coverage_stadium_max_half_length_m: float = field(default=6.0, metadata=_rng(0.0, None))
    # Coverage mode only: a stop spirals only if the mean coverage on the first ring it would
    # fly (radius 2 r) is at most this (1 = no test); otherwise it jumps. A spiral started
    # against covered ground sweeps it again; 0.15 lets the path that led there cross the ring.
    coverage_spiral_max_covered: float = field(default=0.15, metadata=_rng(0.0, 1.0))
    # Coverage mode only: a jump heads for the candidate with the best residual / (distance +
    # this), i.e. the residual discounted by distance on this scale (m).
    coverage_transit_horizon_m: float = field(default=6.0, metadata=_rng(0.0, None))


@dataclass(frozen=True)
class FollowerConfig:
    """§3.3.2–3.3.4 settings (SPEC §6–8).

    The thesis's parameters keep the thesis's values. The fields after ``yaw_deg`` are our
    additions (SPEC §7 leaves them open); ``FollowerConfig.thesis_law()`` switches every one of
    them off and gives the plain law of eq. 3.36 with the speed profile of eq. 3.31.
    """

    v_des: float = field(default=0.7, metadata=_rng(0.0, None))
    sigmoid_c: float = 2.0
    curvature_gain: float = field(default=0.0, metadata=_rng(0.0, None))
    kp: tuple[float, float, float] = (5.5, 5.5, 4.5)
    ki: tuple[float, float, float] = (0.5, 0.5, 0.75)
    kv: tuple[float, float, float] = (2.0, 2.0, 1.0)
    max_acceleration: float = field(default=3.0, metadata=_rng(0.0, None))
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
    duration_s: float = field(default=120.0, metadata=_rng(0.0, None))
    start_mode: Literal["takeoff", "airborne"] = "takeoff"
    # End the survey early once the trajectory score (fraction of the map's mass) reaches it; 0: off.
    target_score: float = field(default=0.0, metadata=_rng(0.0, 1.0))
    # How often the flown position is handed to the planner (coverage) and the estimator.
    observe_period_s: float = field(default=0.1, metadata=_rng(0.0, None))
    map_poll_period_s: float = field(default=0.5, metadata=_rng(0.01, None))
    start_tolerance_m: float = field(default=0.1, metadata=_rng(0.0, None))  # hover this near the start
    transit_timeout_s: float = field(default=120.0, metadata=_rng(0.0, None))  # vehicle seconds
    takeoff_timeout_s: float = field(default=30.0, metadata=_rng(0.0, None))  # wall s, as the next two
    land_timeout_s: float = field(default=60.0, metadata=_rng(0.0, None))
    disarm_timeout_s: float = field(default=5.0, metadata=_rng(0.0, None))
    # After a link-failsafe hold, how long to wait for the link before giving up on landing.
    recovery_timeout_s: float = field(default=5.0, metadata=_rng(0.0, None))
    # Vehicle seconds: blend from the autopilot's last command to the follower's; mean
    # ATTITUDE_TARGET thrust in hover before the hand-over (else MPC_THR_HOVER, else config).
    handover_blend_s: float = field(default=1.0, metadata=_rng(0.0, 10.0))
    hover_sample_s: float = field(default=0.5, metadata=_rng(0.0, 10.0))
    planner_buffer: int = field(default=4, metadata=_rng(1, 100))  # waypoints computed ahead
    envelope: EnvelopeConfig = field(default_factory=EnvelopeConfig)


@dataclass(frozen=True)
class VehicleConfig:
    """What the companion assumes about the airframe (PX4 SIH quadx by default, SPEC §9)."""

    mass_kg: float = field(default=1.0, metadata=_rng(0.0, None))
    hover_thrust: float = field(default=0.49, metadata=_rng(0.0, 1.0))


@dataclass(frozen=True)
class LinkConfig:
    """MAVLink link settings."""

    backend: Literal["pymavlink", "mavsdk"] = "pymavlink"
    heartbeat_timeout_s: float = field(default=3.0, metadata=_rng(0.0, None))
    # 0.25 s: with the watchdog polling every 10 ms a blackout is caught within 0.3 s of wall time.
    pose_timeout_s: float = field(default=0.25, metadata=_rng(0.0, None))
    command_timeout_s: float = field(default=1.0, metadata=_rng(0.0, None))
    command_retries: int = field(default=3, metadata=_rng(0, None))
    command_in_progress_timeout_s: float = field(default=10.0, metadata=_rng(0.0, None))  # after IN_PROGRESS
    connect_timeout_s: float = field(default=10.0, metadata=_rng(0.0, None))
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


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        return f"a list of {len(args)} numbers"
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, key: str) -> Any:
    """Check ``value`` against the annotation ``tp``; return it in the field's type."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if value is None:
            value = {}
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping of settings, got {type(value).__name__}")
        return from_dict(tp, value, prefix=key + ".")
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, key)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if errors else f"{key}: invalid value {value!r}")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {_type_name(tp)}, got {len(value)} values")
        return tuple(_convert(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported setting type {tp!r}")  # a bug in a dataclass, not input


def _check_metadata(value: Any, meta: typing.Mapping, key: str) -> None:
    if "choices" in meta and value not in meta["choices"]:
        raise ConfigError(
            f"{key}: expected one of {', '.join(map(str, meta['choices']))}, got {value!r}"
        )
    if "range" in meta:
        lo, hi = meta["range"]
        values = value if isinstance(value, tuple) else (value,)
        for v in values:
            if lo is not None and v < lo:
                raise ConfigError(f"{key}: {v!r} is below the minimum {lo}")
            if hi is not None and v > hi:
                raise ConfigError(f"{key}: {v!r} is above the maximum {hi}")


def from_dict(cls: type, data: typing.Mapping[str, Any], prefix: str = "") -> Any:
    """Build the dataclass ``cls`` from a mapping, refusing unknown keys and wrong types."""
    if not isinstance(data, typing.Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or 'config'}: expected a mapping")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        raise ConfigError(
            f"{prefix}{unknown[0]}: unknown setting (known: {', '.join(sorted(fields))})"
        )
    kwargs = {}
    for name, value in data.items():
        key = prefix + name
        converted = _convert(value, hints[name], key)
        _check_metadata(converted, fields[name].metadata, key)
        kwargs[name] = converted
    try:
        obj = cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{prefix.rstrip('.') or 'config'}: {exc}") from exc
    _check_consistency(obj, prefix)
    return obj


def _check_consistency(obj: Any, prefix: str) -> None:
    if isinstance(obj, FollowerConfig) and obj.thrust_min >= obj.thrust_max:
        raise ConfigError(f"{prefix}thrust_min: must be below thrust_max")


def load_config(path: str | Path | None = None) -> CompanionConfig:
    """Read a companion YAML config; ``None`` gives the defaults (thesis values)."""
    if path is None:
        return CompanionConfig()
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not a text file ({exc.reason})") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    try:
        return from_dict(CompanionConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
