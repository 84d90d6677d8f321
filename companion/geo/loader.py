"""One route in for georeferenced maps: a GeoTIFF raster or a GeoJSON mixture, by file suffix."""

from __future__ import annotations

from pathlib import Path

from companion.errors import MapError
from companion.geo.frames import EarthModel, Home
from companion.geo.geojson import load_geojson
from companion.geo.geotiff import DEFAULT_MAX_CELLS, load_geotiff
from companion.geo.placement import Placement
from companion.maps import UncertaintyMap

__all__ = ["load_georeferenced", "GEO_SUFFIXES"]

GEOTIFF_SUFFIXES = (".tif", ".tiff")
GEOJSON_SUFFIXES = (".geojson", ".json")
GEO_SUFFIXES = GEOTIFF_SUFFIXES + GEOJSON_SUFFIXES


def load_georeferenced(
    path,
    home: Home,
    *,
    require_home_inside: bool = True,
    max_cells: int = DEFAULT_MAX_CELLS,
    resolution_m: float | None = None,
    max_projection_error_m: float | None = None,
    earth: EarthModel = "wgs84",
) -> tuple[UncertaintyMap, Placement]:
    """A map file placed in ``home``'s local NED frame, with how it was placed.

    ``.tif``/``.tiff``: a single-band raster as a ``GridMap`` (``max_cells``, ``resolution_m``,
    ``max_projection_error_m`` apply, see ``load_geotiff``);
    ``.geojson``/``.json``: a ``GaussianMixture``. Refused maps raise ``MapError``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in GEOTIFF_SUFFIXES:
        return load_geotiff(
            path, home, require_home_inside=require_home_inside, max_cells=max_cells,
            resolution_m=resolution_m, max_projection_error_m=max_projection_error_m, earth=earth,
        )
    if suffix in GEOJSON_SUFFIXES:
        return load_geojson(path, home, require_home_inside=require_home_inside, earth=earth)
    raise MapError(f"{path}: unknown georeferenced map format {suffix or '(no extension)'} (use .tif, .tiff, .geojson or .json)")
