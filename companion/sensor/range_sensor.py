"""A range sensor (gas, smoke; issue 15): a small disc seen only from a low altitude.

Pure numerics. Below ``max_altitude_m`` it sees the disc of ``radius_m`` around the point
below it with the detection probability ``detection.p_max`` times the speed factor (the
sensor's response time: ``max_useful_speed``); above it, nothing (weight 0).
"""

from __future__ import annotations

import math

import numpy as np

from companion.sensor.detection import Detection
from companion.sensor.disc import Disc
from companion.sensor.looks import check_looks

__all__ = ["RangeSensor", "RangeView"]


class RangeView:
    """The range sensor's footprint from one altitude and speed: a disc scaled by ``p``."""

    def __init__(self, radius_m: float, probability: float):
        self._disc = Disc(radius_m)
        self.probability = float(probability)

    @property
    def reach(self) -> float:
        return self._disc.reach

    @property
    def swath(self) -> float:
        return self._disc.swath

    @property
    def area(self) -> float:
        return self._disc.area

    def weights(self, d_north, d_east, edge: float) -> np.ndarray:
        return self.probability * self._disc.weights(d_north, d_east, edge)

    def swept(self, d_north, d_east, segment) -> np.ndarray:
        return self.probability * self._disc.swept(d_north, d_east, segment).astype(float)


class RangeSensor(RangeView):
    """A gas/smoke sensor flown at ``altitude_m`` (module docstring)."""

    def __init__(self, radius_m: float, max_altitude_m: float, detection: Detection | None = None,
                 altitude_m: float | None = None, looks: str = "passes"):
        if not (math.isfinite(float(max_altitude_m)) and max_altitude_m > 0):
            raise ValueError(f"range sensor max_altitude_m must be > 0, got {max_altitude_m!r}")
        self.radius_m = float(radius_m)
        self.max_altitude_m = float(max_altitude_m)
        self.detection = detection if detection is not None else Detection()
        self.looks = check_looks(looks)
        self._altitude = float(max_altitude_m if altitude_m is None else altitude_m)
        if not (math.isfinite(self._altitude) and self._altitude > 0):
            raise ValueError(f"range sensor altitude_m must be > 0, got {altitude_m!r}")
        super().__init__(radius_m, self._p(self._altitude, 0.0))

    def __repr__(self) -> str:
        return f"RangeSensor(radius_m={self.radius_m:g}, max_altitude_m={self.max_altitude_m:g}, altitude_m={self._altitude:g})"

    def _p(self, altitude_m: float, speed: float) -> float:
        if altitude_m > self.max_altitude_m:
            return 0.0
        return float(self.detection.p_max * self.detection.speed_factor(speed))

    @property
    def altitude_m(self) -> float:
        return self._altitude

    @property
    def max_useful_speed(self) -> float:
        return self.detection.max_useful_speed

    def weights_at(self, d_north, d_east, edge: float, altitude_m, rpy, speed) -> np.ndarray:
        h = np.asarray(altitude_m, dtype=float)
        p = np.where(h > self.max_altitude_m, 0.0, self.detection.p_max * self.detection.speed_factor(speed))
        return p * self._disc.weights(np.asarray(d_north, dtype=float), np.asarray(d_east, dtype=float), edge)

    def reach_at(self, altitude_m, rpy) -> float:
        return self.radius_m

    def at(self, altitude_m: float, rpy=(0.0, 0.0, 0.0), speed: float = 0.0) -> RangeView:
        return RangeView(self.radius_m, self._p(float(altitude_m), speed))

    def at_altitude(self, altitude_m: float) -> "RangeSensor":
        return RangeSensor(self.radius_m, self.max_altitude_m, self.detection, altitude_m, self.looks)
