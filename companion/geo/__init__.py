"""Georeferenced maps: GeoTIFF rasters and GeoJSON mixtures placed in the vehicle's local NED
frame at its home (azimuthal equidistant, see ``frames``), and maps written back as GeoTIFF."""

from companion.geo.frames import Distortion, Home, LocalFrame
from companion.geo.geojson import load_geojson
from companion.geo.geotiff import DEFAULT_MAX_CELLS, load_geotiff
from companion.geo.geotiff_write import utm_crs_for, write_geotiff
from companion.geo.loader import GEO_SUFFIXES, load_georeferenced
from companion.geo.placement import Placement

__all__ = [
    "Home",
    "LocalFrame",
    "Distortion",
    "Placement",
    "load_georeferenced",
    "load_geotiff",
    "load_geojson",
    "write_geotiff",
    "utm_crs_for",
    "DEFAULT_MAX_CELLS",
    "GEO_SUFFIXES",
]
