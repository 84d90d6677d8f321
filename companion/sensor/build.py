"""The sensor model of a ``SensorConfig`` (issue 15): a ``Disc``, ``Camera`` or ``RangeSensor``."""

from __future__ import annotations

from companion.sensor.altitude import best_altitude
from companion.sensor.camera import Camera
from companion.sensor.detection import Detection
from companion.sensor.disc import Disc
from companion.sensor.pose import max_useful_speed
from companion.sensor.range_sensor import RangeSensor
from companion.sensor.settings import SensorConfig

__all__ = ["build_sensor", "survey_altitude", "flight_config"]


def survey_altitude(cfg: SensorConfig, mission_altitude_m: float) -> float:
    """The altitude the sensor is flown at: ``cfg.altitude_m`` (0: the mission's), or with
    ``choose_altitude`` the best one within the limits (``best_altitude``)."""
    if cfg.min_altitude_m > cfg.max_altitude_m:
        raise ValueError(f"sensor.min_altitude_m ({cfg.min_altitude_m:g}) is above sensor.max_altitude_m ({cfg.max_altitude_m:g})")
    h = cfg.altitude_m if cfg.altitude_m > 0 else float(mission_altitude_m)
    if cfg.choose_altitude and cfg.model != "disc":
        h = best_altitude(_model(cfg, h, 0.0), (cfg.min_altitude_m, cfg.max_altitude_m))
    return h


def _model(cfg: SensorConfig, altitude_m: float, disc_radius_m: float):
    det = Detection(**cfg.detection_kwargs())
    if cfg.model == "camera":
        return Camera(cfg.hfov_deg, cfg.vfov_deg, cfg.mount_pitch_deg, cfg.gimballed, det, altitude_m, cfg.max_range_m, cfg.looks)
    if cfg.model == "range":
        return RangeSensor(cfg.range_radius_m, cfg.range_max_altitude_m, det, altitude_m, cfg.looks)
    return Disc(disc_radius_m)


def build_sensor(cfg: SensorConfig, disc_radius_m: float, mission_altitude_m: float):
    """The model of ``cfg`` at its survey altitude (``survey_altitude``); ``disc`` is the
    thesis's disc of ``disc_radius_m``. Raises ``ValueError`` naming the key when the
    altitude makes the sensor blind (a range sensor above ``range_max_altitude_m``)."""
    h = survey_altitude(cfg, mission_altitude_m)
    if cfg.model == "range" and h > cfg.range_max_altitude_m:
        raise ValueError(f"sensor.range_max_altitude_m: the range sensor sees nothing at the survey altitude {h:g} m "
                         f"(above {cfg.range_max_altitude_m:g} m); lower sensor.altitude_m or mission.altitude_m")
    return _model(cfg, h, disc_radius_m)


def flight_config(config):
    """Issue 15: ``(config, sensor, notes)`` for a flight of the companion config ``config``
    (a ``CompanionConfig``): the sensor model (``build_sensor``); with a model other than the
    disc, ``mission.altitude_m`` becomes its survey altitude (``sensor.altitude_m``, or the
    chosen one with ``choose_altitude``); with ``sensor.cap_speed`` ``follower.v_des`` is
    capped at the model's useful speed. ``notes`` says what changed. ``ValueError`` (naming
    the key) when the model cannot be flown."""
    import dataclasses

    s = config.sensor
    if s.altitude_per_peak and s.model == "disc":
        raise ValueError("sensor.altitude_per_peak: the disc sees the same at any altitude; use a camera or a range sensor")
    sensor = build_sensor(s, config.planner.sensor_radius_m, config.mission.altitude_m)
    notes = []
    if s.model != "disc" and sensor.altitude_m != config.mission.altitude_m:
        notes.append(f"survey altitude {sensor.altitude_m:.2f} m from the sensor (mission.altitude_m was {config.mission.altitude_m:g})")
        config = dataclasses.replace(config, mission=dataclasses.replace(config.mission, altitude_m=float(sensor.altitude_m)))
    vmax = max_useful_speed(sensor)
    if s.cap_speed and config.follower.v_des > vmax:
        notes.append(f"follower.v_des {config.follower.v_des:g} m/s capped at the sensor's useful speed {vmax:g} m/s")
        config = dataclasses.replace(config, follower=dataclasses.replace(config.follower, v_des=float(vmax)))
    return config, sensor, notes
