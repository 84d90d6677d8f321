"""Uncertainty maps over the horizontal plane (north, east) of the local NED frame, in metres.

Two kinds, one interface (``value``, ``gradient``, ``second_differences``, ``bounds``):
``GaussianMixture`` (eq. 2.26, ``mixture``) and ``GridMap`` (Definition 8, ``grid``). Reading
them from files with limits (``io``, ``readers``, ``limits``), numerical checks (``checks``)
and the sources of new maps in flight (``sources``). Bad maps raise
``companion.errors.MapError`` naming the problem.
"""

from __future__ import annotations

from companion.errors import MapError
from companion.maps.base import Bounds, UncertaintyMap
from companion.maps.checks import check_map
from companion.maps.grid import GridMap
from companion.maps.io import load_map, load_map_stamped, map_from_dict, parse_map
from companion.maps.limits import MapLimits
from companion.maps.mixture import GaussianMixture, random_mixture
from companion.maps.sources import EstimatorConfig, FileMapSource, MapSource, SimulatedEstimator

__all__ = [
    "Bounds",
    "UncertaintyMap",
    "GaussianMixture",
    "GridMap",
    "random_mixture",
    "load_map",
    "load_map_stamped",
    "parse_map",
    "map_from_dict",
    "check_map",
    "MapLimits",
    "MapSource",
    "FileMapSource",
    "EstimatorConfig",
    "SimulatedEstimator",
    "MapError",
]
