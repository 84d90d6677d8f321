"""What a pose sees on the ground: the ``Footprint`` contract (SPEC §1's sensor; issue 10).

A footprint is built for the flown altitude and describes, in the map plane (north, east)
metres around the sensor's ground point, where the sensor sees and with what weight. Every
consumer reads it through this protocol and nothing else:

* ``weights(d_north, d_east, edge)``: the seen share in [0, 1] of a raster cell of side
  ``edge`` whose centre is at the offsets from the pose (broadcast arrays), anti-aliased at the
  rim; the score's ``CoverageRaster`` and the baselines stamp it;
* ``swept(d_north, d_east, segment)``: which points at the offsets from a segment's start the
  sensor sees while its ground point moves along ``segment`` ((2,), or (..., 2) for a batch of
  segments broadcasting with the offsets): booleans, or (a sensor with a detection model,
  issue 15) the best detection probability in [0, 1]; the coverage mode's ``CoverageField``
  marks it;
* ``reach``: the farthest ground distance seen (m): the window a rasterizer must look at;
* ``swath``: the width (m) of the strip swept flying straight, which is the lane width of a
  lawnmower and the ring spacing of a coverage spiral (no gaps, no overlap);
* ``area``: the ground area seen from one pose (m^2), for the score's upper bound.

A different sensor (a camera's rectangle, a range sensor's annulus) is one module with a
class implementing these five members; one whose footprint depends on the pose (altitude,
attitude, speed) also implements ``companion.sensor.pose.PoseSensor``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Footprint"]


@runtime_checkable
class Footprint(Protocol):
    """The ground seen from one pose, with weights (module docstring)."""

    @property
    def reach(self) -> float: ...

    @property
    def swath(self) -> float: ...

    @property
    def area(self) -> float: ...

    def weights(self, d_north: np.ndarray, d_east: np.ndarray, edge: float) -> np.ndarray: ...

    def swept(self, d_north: np.ndarray, d_east: np.ndarray, segment: np.ndarray) -> np.ndarray: ...
