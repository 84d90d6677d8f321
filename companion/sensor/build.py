"""The sensor model of a ``SensorConfig`` (issue 15): a ``Disc``, ``Camera`` or ``RangeSensor``."""

from __future__ import annotations

from companion.sensor.altitude import best_altitude
from companion.sensor.camera import Camera
from companion.sensor.detection import Detection
from companion.sensor.disc import Disc
from companion.sensor.range_sensor import RangeSensor
from companion.sensor.settings import SensorConfig

__all__ = ["build_sensor", "survey_altitude"]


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
        return Camera(cfg.hfov_deg, cfg.vfov_deg, cfg.mount_pitch_deg, cfg.gimballed, det, altitude_m, cfg.max_range_m)
    if cfg.model == "range":
        return RangeSensor(cfg.range_radius_m, cfg.range_max_altitude_m, det, altitude_m)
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
