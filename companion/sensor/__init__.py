"""What the sensor sees: ``Footprint`` (the contract) and ``Disc`` (the thesis's sensor).

Pure numerics. ``as_footprint`` turns the config's ``sensor_radius_m`` (a number) into a
``Disc`` and passes a ``Footprint`` through, so every rasterizer takes either.
"""

from __future__ import annotations

import numbers

from companion.sensor.disc import Disc
from companion.sensor.footprint import Footprint

__all__ = ["Footprint", "Disc", "as_footprint"]


def as_footprint(sensor) -> Footprint:
    """A number is a disc radius (m); a ``Footprint`` is returned as is."""
    if isinstance(sensor, numbers.Real) and not isinstance(sensor, bool):
        return Disc(float(sensor))
    if isinstance(sensor, Footprint):
        return sensor
    raise TypeError(f"a sensor footprint must be a radius in metres or a Footprint, got {sensor!r}")
