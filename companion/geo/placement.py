"""Where a georeferenced map lies relative to the vehicle's home, and the home-inside check."""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion.errors import MapError
from companion.geo.frames import Home

__all__ = ["Placement", "distance_to_bounds", "check_home_inside"]

Bounds = tuple[float, float, float, float]  # north_min, north_max, east_min, east_max (local m)


@dataclass(frozen=True)
class Placement:
    """How a map file was placed in the local NED frame of ``home``.

    ``source_bounds`` are in the source's own CRS and order (GeoTIFF: left, bottom, right, top
    in CRS units; GeoJSON: west, south, east, north in degrees). ``local_bounds`` are the
    resulting map's (north_min, north_max, east_min, east_max) in metres. ``resolution_m`` is the
    grid cell (``None`` for a mixture). ``max_projection_error_m`` is the worst difference
    between planar and geodesic distance over the map (``LocalFrame.distortion``).
    ``nodata_cells`` counts source pixels that were nodata (read as 0); ``filled_cells`` the
    local grid nodes outside the source's footprint (set to 0).
    """

    path: str
    home: Home
    crs: str
    source_bounds: tuple[float, float, float, float]
    local_bounds: Bounds
    resolution_m: float | None
    max_projection_error_m: float
    max_area_scale_error: float
    home_inside: bool
    distance_to_home_m: float
    earth: str = "wgs84"
    nodata_cells: int = 0
    filled_cells: int = 0

    def summary(self) -> str:
        """One line for logs and the command line."""
        b = self.local_bounds
        res = f", {self.resolution_m:.3g} m cells" if self.resolution_m else ""
        where = "contains home" if self.home_inside else f"{self.distance_to_home_m:.1f} m from home"
        return (
            f"{self.path}: {self.crs} -> local NED north [{b[0]:.1f}, {b[1]:.1f}] east [{b[2]:.1f}, {b[3]:.1f}] m"
            f"{res}; {where}; projection error <= {self.max_projection_error_m:.3g} m;"
            f" {self.nodata_cells} nodata pixels, {self.filled_cells} filled cells"
        )


def distance_to_bounds(bounds: Bounds, north: float = 0.0, east: float = 0.0) -> float:
    """Euclidean distance (m) from a point to the rectangle ``bounds``; 0 inside or on it."""
    dn = max(bounds[0] - north, 0.0, north - bounds[1])
    de = max(bounds[2] - east, 0.0, east - bounds[3])
    return math.hypot(dn, de)


def check_home_inside(what: str, bounds: Bounds, home: Home, require_home_inside: bool) -> tuple[bool, float]:
    """(home inside?, distance from home to the map); refuses an outside map if required."""
    d = distance_to_bounds(bounds)
    inside = d == 0.0
    if not inside and require_home_inside:
        n = min(max(0.0, bounds[0]), bounds[1])
        e = min(max(0.0, bounds[2]), bounds[3])
        raise MapError(
            f"{what}: the map does not contain home ({home.lat_deg:.6f}, {home.lon_deg:.6f}); its nearest"
            f" point is {d:.1f} m away (north {n:.1f} m, east {e:.1f} m); set require_home_inside=False to accept it"
        )
    return inside, d
