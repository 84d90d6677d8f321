"""What the sensor sees: ``Footprint`` (the contract) and its models (issue 10, issue 15).

Pure numerics. ``as_footprint`` turns the config's ``sensor_radius_m`` (a number) into a
``Disc`` and passes a ``Footprint`` through, so every rasterizer takes either. A model whose
footprint depends on the pose (``Camera``, ``RangeSensor``) is also a ``PoseSensor``:
``footprint_at(sensor, altitude, rpy, speed)`` gives its footprint from a pose, and as a plain
``Footprint`` it is its view flown level at its survey altitude.
"""

from __future__ import annotations

import math
import numbers

from companion.sensor.altitude import altitude_for_budget, best_altitude, effective_width, predicted_detection
from companion.sensor.camera import Camera, CameraView
from companion.sensor.detection import Detection
from companion.sensor.disc import Disc
from companion.sensor.footprint import Footprint
from companion.sensor.looks import ArcClock, LayeredLooks, PassLooks, crossing_gap, looks_of
from companion.sensor.pose import PoseSensor, footprint_at, max_useful_speed, rpy_from_quaternion
from companion.sensor.range_sensor import RangeSensor

__all__ = [
    "Footprint", "Disc", "as_footprint", "Camera", "CameraView", "Detection", "RangeSensor",
    "PoseSensor", "footprint_at", "max_useful_speed", "rpy_from_quaternion", "best_altitude",
    "effective_width", "equal_area_disc", "altitude_for_budget", "predicted_detection",
    "looks_of", "PassLooks", "LayeredLooks", "ArcClock", "crossing_gap",
]


def as_footprint(sensor) -> Footprint:
    """A number is a disc radius (m); a ``Footprint`` is returned as is."""
    if isinstance(sensor, numbers.Real) and not isinstance(sensor, bool):
        return Disc(float(sensor))
    if isinstance(sensor, Footprint):
        return sensor
    raise TypeError(f"a sensor footprint must be a radius in metres or a Footprint, got {sensor!r}")


def equal_area_disc(sensor) -> Disc:
    """The disc with the area of ``sensor``'s footprint (the sensor-blind planner's sensor)."""
    return Disc(math.sqrt(as_footprint(sensor).area / math.pi))
