"""The vehicle's local NED frame anchored at its home, and geodetic <-> (north, east) conversion.

Projection (SPEC §9 frames; choice): the azimuthal equidistant projection (``+proj=aeqd``)
centred on home, on the WGS84 ellipsoid, through pyproj. Why this one:

* distance and azimuth from home are exact geodesic values, so "how far is the map from home"
  and the position of any point relative to the vehicle's origin carry no projection error;
* it is the projection PX4 itself uses for its local frame (``lib/geo``'s ``MapProjection``,
  azimuthal equidistant around the EKF origin, on a sphere of radius 6 371 000 m).
  ``earth="px4_sphere"`` reproduces PX4's sphere, so a map lines up with ``LOCAL_POSITION_NED``;
  that model's distances differ from the WGS84 ground by about 0.1-0.3 % (latitude dependent:
  metres at a kilometre), a model difference, not a projection error;
* the distortion away from home is tiny at field scale: the scale along circles around home is
  ``(rho/R) / sin(rho/R) ~ 1 + rho^2 / (6 R^2)``, 4e-9 at 1 km, 1e-6 at 15 km.

The error actually incurred over a map's extent is measured, not assumed:
``LocalFrame.distortion`` compares planar distances in the frame with geodesic distances
(``pyproj.Geod.inv`` on the frame's Earth model) between sample points spread over the map, and
areas with the projection's areal scale factor. Down is ``alt0 - alt`` (altitudes above the same
datum as home's; the Earth's curvature below the tangent plane, about rho^2 / 2R = 8 cm at 1 km,
is not applied: PX4 does not apply it either).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pyproj

from companion.errors import MapError

__all__ = ["Home", "LocalFrame", "Distortion", "EarthModel", "PX4_EARTH_RADIUS_M"]

EarthModel = Literal["wgs84", "px4_sphere"]
PX4_EARTH_RADIUS_M = 6_371_000.0  # PX4 CONSTANTS_RADIUS_OF_EARTH (lib/geo)


@dataclass(frozen=True)
class Home:
    """The local frame's origin: geodetic latitude and longitude (degrees), altitude (metres)."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self):
        for name in ("lat_deg", "lon_deg", "alt_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise MapError(f"home: {name} must be a finite number, got {v!r}")
        if not -90.0 < self.lat_deg < 90.0:
            raise MapError(f"home: lat_deg {self.lat_deg} is outside (-90, 90)")
        if not -180.0 <= self.lon_deg <= 180.0:
            raise MapError(f"home: lon_deg {self.lon_deg} is outside [-180, 180]")

    @classmethod
    def from_mavlink(cls, latitude_e7: int, longitude_e7: int, altitude_mm: int) -> "Home":
        """From HOME_POSITION / GLOBAL_POSITION_INT fields: degE7, degE7, mm (AMSL)."""
        return cls(latitude_e7 * 1e-7, longitude_e7 * 1e-7, altitude_mm * 1e-3)


@dataclass(frozen=True)
class Distortion:
    """Projection error of a frame over a region, against its Earth model's geodesic."""

    max_distance_error_m: float  # worst |planar - geodesic| distance between two sample points
    max_relative_distance_error: float  # worst of that error divided by the geodesic distance
    max_area_scale_error: float  # worst |areal scale factor - 1| at the sample points


class LocalFrame:
    """Local NED frame at ``home``: azimuthal equidistant (north, east) metres, down = alt0 - alt."""

    def __init__(self, home: Home, earth: EarthModel = "wgs84"):
        if earth == "wgs84":
            datum = "+ellps=WGS84"
        elif earth == "px4_sphere":
            datum = f"+R={PX4_EARTH_RADIUS_M:.0f}"
        else:
            raise MapError(f"local frame: earth must be 'wgs84' or 'px4_sphere', got {earth!r}")
        self.home = home
        self.earth = earth
        self.crs = pyproj.CRS.from_proj4(
            f"+proj=aeqd +lat_0={home.lat_deg!r} +lon_0={home.lon_deg!r} {datum} +x_0=0 +y_0=0 +units=m +no_defs"
        )
        # The geodetic side is always WGS84 lon/lat (GeoJSON, GPS); for the sphere model PROJ
        # takes the same angles as spherical ones, which is what PX4 does with its GPS fix.
        self._geodetic = pyproj.CRS.from_epsg(4326)
        self._fwd = pyproj.Transformer.from_crs(self._geodetic, self.crs, always_xy=True)
        self._inv = pyproj.Transformer.from_crs(self.crs, self._geodetic, always_xy=True)
        self._proj = pyproj.Proj(self.crs)
        # Distortion is measured against the geodesic of the frame's own Earth model.
        self._geod = pyproj.Geod(ellps="WGS84") if earth == "wgs84" else pyproj.Geod(a=PX4_EARTH_RADIUS_M, f=0.0)

    def __repr__(self) -> str:
        h = self.home
        return f"LocalFrame(home=({h.lat_deg:.7f}, {h.lon_deg:.7f}, {h.alt_m:.2f} m), earth={self.earth})"

    def geodetic_to_ne(self, lat_deg, lon_deg) -> np.ndarray:
        """Latitude/longitude (degrees, any shape) -> (..., 2) local (north, east) metres."""
        east, north = self._fwd.transform(np.asarray(lon_deg, float), np.asarray(lat_deg, float))
        return np.stack([np.asarray(north, float), np.asarray(east, float)], axis=-1)

    def ne_to_geodetic(self, ne) -> tuple[np.ndarray, np.ndarray]:
        """(..., 2) local (north, east) metres -> (latitude, longitude) in degrees."""
        p = np.asarray(ne, float)
        lon, lat = self._inv.transform(p[..., 1], p[..., 0])
        return np.asarray(lat, float), np.asarray(lon, float)

    def geodetic_to_ned(self, lat_deg, lon_deg, alt_m) -> np.ndarray:
        """Latitude, longitude (degrees), altitude (m, home's datum) -> (..., 3) local NED."""
        ne = self.geodetic_to_ne(lat_deg, lon_deg)
        down = self.home.alt_m - np.asarray(alt_m, float)
        return np.concatenate([ne, np.broadcast_to(down, ne.shape[:-1])[..., None]], axis=-1)

    def distortion(self, bounds, samples: int = 9) -> Distortion:
        """Projection error over ``bounds`` (north_min, north_max, east_min, east_max) in metres.

        ``samples`` x ``samples`` points spread over the rectangle (its corners included) and
        home itself; distances between every pair, planar against geodesic.
        """
        n = np.linspace(bounds[0], bounds[1], samples)
        e = np.linspace(bounds[2], bounds[3], samples)
        ne = np.concatenate([np.stack(np.meshgrid(n, e, indexing="ij"), -1).reshape(-1, 2), [[0.0, 0.0]]])
        lat, lon = self.ne_to_geodetic(ne)
        i, j = np.triu_indices(len(ne), k=1)
        planar = np.hypot(*(ne[i] - ne[j]).T)
        _, _, geodesic = self._geod.inv(lon[i], lat[i], lon[j], lat[j])
        err = np.abs(planar - np.asarray(geodesic))
        ok = geodesic > 0
        rel = float(np.max(err[ok] / np.asarray(geodesic)[ok])) if np.any(ok) else 0.0
        factors = self._proj.get_factors(lon, lat)
        area = float(np.max(np.abs(np.asarray(factors.areal_scale) - 1.0)))
        return Distortion(float(err.max()), rel, area)
