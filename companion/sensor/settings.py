"""The sensor's section of the companion config (``sensor:`` in YAML; issue 15).

Defaults are the thesis's sensor: a disc (of ``planner.sensor_radius_m``) at any altitude,
speed and attitude. ``companion.config`` loads and checks it (unknown keys, types, ranges);
``build_sensor`` turns it into a model (``companion.sensor.Disc``, ``Camera``, ``RangeSensor``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

__all__ = ["SensorConfig"]


def _rng(lo: float | None, hi: float | None, above_min: bool = False) -> dict:
    return {"range": (lo, hi), "above_min": above_min} if above_min else {"range": (lo, hi)}


@dataclass(frozen=True)
class SensorConfig:
    """What the onboard sensor is (issue 15). ``model``: ``disc`` (the thesis: radius
    ``planner.sensor_radius_m``), ``camera`` (pinhole: ``hfov_deg`` across, ``vfov_deg`` along,
    ``mount_pitch_deg`` forward of nadir, ``gimballed``) or ``range`` (gas/smoke: a disc of
    ``range_radius_m`` seen below ``range_max_altitude_m``). Detection probability
    (``companion.sensor.detection``): ``p_max``, ``half_range_m`` (0: no range fall-off),
    ``incidence_exponent``, ``max_useful_speed`` (m/s; 0: none). ``altitude_m`` is the survey
    altitude the plan and score assume (0: ``mission.altitude_m``); with ``choose_altitude``
    the planner picks the altitude of most detection per metre (``best_altitude``) within
    ``min_altitude_m`` .. ``max_altitude_m``; with ``altitude_per_peak`` each spiral gets its own
    altitude within them (``companion.planner.altitude_plan``), reached at most
    ``altitude_slope`` m of climb per m flown. ``yaw_mode``: ``fixed`` (the thesis: the constant
    ``follower.yaw_deg``), ``path`` (a body-fixed forward camera looks where it flies),
    ``hold`` (a gimbal: ``follower.yaw_deg`` held), ``peak`` (towards the map's highest peak),
    within ``yaw_rate_deg_s`` and ``yaw_accel_deg_s2`` (0: unlimited), the setpoint led by ``yaw_lead_s`` (the autopilot's yaw lag, PX4
    about ``1 / MC_YAW_P``) and ``yaw_lead_accel_s2`` (its rate loop; ``companion.follower.yaw.YawPlanner``). ``cap_speed`` caps
    ``follower.v_des`` at the sensor's useful speed. ``looks`` (a camera or range sensor; the
    disc is always ``best``): ``passes`` (default: the best look within a pass, independent
    passes compound, ``P = 1 - prod (1 - p_pass)``) or ``best`` (the best look of the flight),
    in the score and the planner's residual (``companion.sensor.looks``)."""

    model: Literal["disc", "camera", "range"] = "disc"
    hfov_deg: float = field(default=60.0, metadata=_rng(0.0, 179.0, True))
    vfov_deg: float = field(default=45.0, metadata=_rng(0.0, 179.0, True))
    mount_pitch_deg: float = field(default=0.0, metadata=_rng(-90.0, 90.0))
    gimballed: bool = False
    max_range_m: float = field(default=100.0, metadata=_rng(0.0, 100_000.0, True))
    range_radius_m: float = field(default=0.5, metadata=_rng(0.0, 1000.0, True))
    range_max_altitude_m: float = field(default=2.0, metadata=_rng(0.0, 10_000.0, True))
    p_max: float = field(default=1.0, metadata=_rng(0.0, 1.0, True))
    half_range_m: float = field(default=0.0, metadata=_rng(0.0, 100_000.0))
    incidence_exponent: float = field(default=0.0, metadata=_rng(0.0, 10.0))
    max_useful_speed: float = field(default=0.0, metadata=_rng(0.0, 1000.0))
    altitude_m: float = field(default=0.0, metadata=_rng(0.0, 10_000.0))
    choose_altitude: bool = False
    altitude_per_peak: bool = False
    altitude_slope: float = field(default=0.25, metadata=_rng(0.0, 10.0, True))
    min_altitude_m: float = field(default=0.5, metadata=_rng(0.0, 10_000.0, True))
    max_altitude_m: float = field(default=120.0, metadata=_rng(0.0, 10_000.0, True))
    yaw_mode: Literal["fixed", "path", "hold", "peak"] = "fixed"
    yaw_rate_deg_s: float = field(default=45.0, metadata=_rng(0.0, 1000.0, True))
    yaw_lead_s: float = field(default=0.0, metadata=_rng(0.0, 5.0))
    yaw_accel_deg_s2: float = field(default=0.0, metadata=_rng(0.0, 100_000.0))
    yaw_lead_accel_s2: float = field(default=0.0, metadata=_rng(0.0, 5.0))
    cap_speed: bool = True
    looks: Literal["passes", "best"] = "passes"

    def detection_kwargs(self) -> dict:
        """The ``Detection`` arguments (0 means "off": infinite)."""
        return {
            "p_max": self.p_max,
            "half_range_m": self.half_range_m if self.half_range_m > 0 else math.inf,
            "incidence_exponent": self.incidence_exponent,
            "max_useful_speed": self.max_useful_speed if self.max_useful_speed > 0 else math.inf,
        }
