"""The sensor models and scales of ``companion bench coverage --sensor MODEL --scale SCALE``
(issue 15; ``testkit.bench.sensor_coverage`` runs them).

``thesis`` (the default, the earlier rows): the thesis's maps (20-30 m) and its 1 m disc;
``disc`` r = 1 m; ``down`` a camera 60x45 deg, body-fixed, mount 0 deg, at 1.5 m, detection
halving at 3 m slant range, x cos(incidence); ``forward`` the same pitched 30 deg forward;
``range`` a gas sensor (r = 0.5 m, p = 0.9, below 2 m, flown at 1 m); altitudes 0.5..5 m,
ground speed 0.7 m/s (the thesis's ``v_des``).

``field``: the field-scale maps of ``testkit.bench.field`` (the Topanga Canyon risk raster,
1 km x 1 km, and its hot spots as a Gaussian mixture, placed at the raster's centre); the
payload a cheap drone carries for this (**choice**, the numbers' sources): a 640-pixel
thermal core with its 50 x 40 deg lens (FLIR Boson 640 class; the project's
``configs/sensors/thermal_best_altitude.yaml``), body-fixed; detection by the Johnson
criteria: a person seen from above (critical size 0.5 m) is *recognized* with probability
1/2 at 4 cycles = 8 pixels across it (Johnson 1958), at a pixel pitch of
``2 tan(25 deg) / 640`` = 1.457 mrad that is ``0.5 / (8 x 1.457e-3)`` = 43 m of slant range,
the range factor ``1 / (1 + (R / 43)^2)`` being the target-transfer probability function
with exponent 2; x cos(incidence); motion blur above 10 m/s. ``down`` at 40 m (swath 37 m,
p = 0.54 below it), ``forward`` the same pitched 30 deg forward (the ground 7-48 m ahead),
``disc`` r = 20 m (the field scenarios' footprint); survey speed 8 m/s (the field
scenarios' ``v_des``); the altitude decision within 20..120 m (the usual legal ceiling).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.sensor import Camera, Detection, Disc, RangeSensor

__all__ = ["SENSORS", "SCALES", "Scale", "scale_of", "sensor_model", "field_cases", "BLIND_YAW_RAD"]

SENSORS = ("disc", "down", "forward", "range")
SCALES = ("thesis", "field")
#: The yaw today's follower holds without a sensor ``yaw_mode`` (``fixed``: ``follower.yaw_deg``,
#: default 0: north): what a body-fixed camera on today's system looks along whatever the path.
BLIND_YAW_RAD = 0.0


@dataclass(frozen=True)
class Scale:
    """A scale's altitude limits (m) of the aware plans, survey ground speed (m/s), and the
    per-peak altitude plan's slope (m of climb per m flown)."""

    name: str
    altitude_limits: tuple[float, float]
    speed: float
    peak_slope: float = 0.25


_SCALES = {"thesis": Scale("thesis", (0.5, 5.0), 0.7), "field": Scale("field", (20.0, 120.0), 8.0)}

# Johnson recognition of a 0.5 m target at 8 pixels with a 640-pixel, 50 deg lens (module docstring)
FIELD_HALF_RANGE_M = 0.5 / (8.0 * 2.0 * math.tan(math.radians(25.0)) / 640.0)


def scale_of(name: str) -> Scale:
    if name not in _SCALES:
        raise ValueError(f"unknown scale {name!r} (one of {', '.join(SCALES)})")
    return _SCALES[name]


def sensor_model(name: str, looks: str = "passes", scale: str = "thesis"):
    """The bench's sensor model ``name`` at ``scale`` with ``looks`` (module docstring)."""
    if name not in SENSORS:
        raise ValueError(f"unknown sensor {name!r} (one of {', '.join(SENSORS)})")
    if scale_of(scale).name == "field":
        det = Detection(p_max=1.0, half_range_m=FIELD_HALF_RANGE_M, incidence_exponent=1.0, max_useful_speed=10.0)
        if name == "disc":
            return Disc(20.0)
        if name == "range":
            raise ValueError("no field-scale range sensor (a gas sensor flies low: use --scale thesis)")
        pitch = 30.0 if name == "forward" else 0.0
        return Camera(50.0, 40.0, pitch, False, det, altitude_m=40.0, max_range_m=300.0, looks=looks)
    det = Detection(p_max=1.0, half_range_m=3.0, incidence_exponent=1.0, max_useful_speed=2.0)
    if name == "disc":
        return Disc(1.0)
    if name == "down":
        return Camera(60.0, 45.0, 0.0, False, det, altitude_m=1.5, looks=looks)
    if name == "forward":
        return Camera(60.0, 45.0, 30.0, False, det, altitude_m=1.5, looks=looks)
    return RangeSensor(0.5, 2.0, Detection(p_max=0.9, max_useful_speed=1.0), altitude_m=1.0, looks=looks)


def field_cases(seed: int, n_starts: int):
    """[(name, map, starts (n, 2))] at field scale: the Topanga raster and its hot spots, each
    from the home (the map's centre, where the field scenarios start) and ``n_starts - 1``
    seeded starts in its bounds."""
    from companion.geo import Home
    from companion.geo.example import EXAMPLE_LAT_DEG, EXAMPLE_LON_DEG
    from companion.geo.vehicle_home import PendingMap
    from companion.scenario import builtin_path

    rng = np.random.default_rng(seed)
    home = Home(EXAMPLE_LAT_DEG, EXAMPLE_LON_DEG)
    out = []
    for name, file in (("topanga_raster", "topanga_canyon_risk.tif"), ("topanga_hotspots", "topanga_canyon_hotspots.geojson")):
        umap, _ = PendingMap(builtin_path("geo", file)).place(home)
        b = umap.bounds
        extra = np.stack([rng.uniform(b[0], b[1], n_starts - 1), rng.uniform(b[2], b[3], n_starts - 1)], axis=1)
        out.append((name, umap, np.vstack([[0.0, 0.0], extra])))
    return out
