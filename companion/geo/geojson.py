"""A GeoJSON FeatureCollection of Gaussian components (lon/lat) -> a ``GaussianMixture`` in local NED.

Format (RFC 7946: WGS84, positions ``[longitude, latitude]``, a ``crs`` member other than
WGS84/CRS84 is refused)::

    {"type": "FeatureCollection",
     "bbox": [west, south, east, north],                       # or a Polygon feature
     "features": [
       {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
        "properties": {"weight": 0.6, "std_m": 40}},           # or [s_north, s_east]
       {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
        "properties": {"weight": 0.4, "cov_m2": [[900, 200], [200, 1600]]}},  # north/east m^2
       {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[lon, lat], ...]]},
        "properties": {"role": "bounds"}}]}

Means are projected into the local frame; spreads are given on the ground in metres (north,
east) and kept as they are. The map's bounds are the local bounding box of the ``bbox`` (or of
the one Polygon's exterior ring), its edges densified. Every problem is a ``MapError`` whose
message starts with the file name.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from companion.errors import MapError
from companion.geo.frames import EarthModel, Home, LocalFrame
from companion.geo.placement import Placement, check_home_inside
from companion.maps import GaussianMixture

__all__ = ["load_geojson", "MAX_FEATURES", "MAX_FILE_BYTES"]

MAX_FEATURES = 100_000
MAX_FILE_BYTES = 64 * 1024 * 1024
_WGS84_NAMES = {"urn:ogc:def:crs:OGC:1.3:CRS84", "urn:ogc:def:crs:EPSG::4326", "EPSG:4326", "CRS84"}


def _number(v, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise MapError(f"{what}: expected a finite number, got {v!r}")
    return float(v)


def _lonlat(pos, what: str) -> tuple[float, float]:
    if not isinstance(pos, list) or len(pos) not in (2, 3):
        raise MapError(f"{what}: a position must be [longitude, latitude] (optionally altitude), got {pos!r}")
    lon, lat = _number(pos[0], f"{what} longitude"), _number(pos[1], f"{what} latitude")
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise MapError(f"{what}: [{lon}, {lat}] is not [longitude, latitude] in degrees")
    return lon, lat


def _spread(props: dict, what: str) -> np.ndarray:
    """Covariance (2, 2) in north/east m^2 from ``std_m`` or ``cov_m2``."""
    if ("std_m" in props) == ("cov_m2" in props):
        raise MapError(f"{what}: give exactly one of 'std_m' or 'cov_m2' in properties")
    if "std_m" in props:
        s = props["std_m"]
        if isinstance(s, list):
            if len(s) != 2:
                raise MapError(f"{what}: std_m must be a number or [s_north, s_east], got {s!r}")
            sn, se = s
        else:
            sn = se = s
        sn, se = _number(sn, f"{what} std_m"), _number(se, f"{what} std_m")
        if sn <= 0 or se <= 0:
            raise MapError(f"{what}: std_m must be positive, got {s!r}")
        return np.diag([sn * sn, se * se])
    c = props["cov_m2"]
    if not (isinstance(c, list) and len(c) == 2 and all(isinstance(r, list) and len(r) == 2 for r in c)):
        raise MapError(f"{what}: cov_m2 must be [[nn, ne], [ne, ee]] in m^2, got {c!r}")
    cov = np.array([[_number(x, f"{what} cov_m2") for x in r] for r in c])
    if not np.isclose(cov[0, 1], cov[1, 0]) or cov[0, 0] <= 0 or np.linalg.det(cov) <= 0:
        raise MapError(f"{what}: cov_m2 {c!r} is not symmetric positive definite")
    return cov


def _read(path: Path) -> dict:
    if not path.is_file():
        raise MapError(f"{path}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise MapError(f"{path}: {path.stat().st_size} bytes is more than the {MAX_FILE_BYTES} allowed")
    try:
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=lambda c: float("nan"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MapError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise MapError(f"{path}: expected a GeoJSON FeatureCollection")
    crs = data.get("crs")
    if crs is not None:
        name = crs.get("properties", {}).get("name") if isinstance(crs, dict) else None
        if name not in _WGS84_NAMES:
            raise MapError(f"{path}: CRS {name or crs!r} is not WGS84 longitude/latitude (RFC 7946 GeoJSON only)")
    features = data.get("features")
    if not isinstance(features, list) or not features:
        raise MapError(f"{path}: 'features' must be a non-empty list")
    if len(features) > MAX_FEATURES:
        raise MapError(f"{path}: {len(features)} features is more than the {MAX_FEATURES} allowed")
    return data


def _bounds_ring(data: dict, polygons: list, what: str) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Lon/lat (n, 2) along the bounds' outline, and (west, south, east, north)."""
    if "bbox" in data:
        b = data["bbox"]
        if not isinstance(b, list) or len(b) not in (4, 6):
            raise MapError(f"{what}: bbox must be [west, south, east, north], got {b!r}")
        vals = [_number(v, f"{what} bbox") for v in b]
        w, s, e, n = (vals[0], vals[1], vals[2], vals[3]) if len(b) == 4 else (vals[0], vals[1], vals[3], vals[4])
        _lonlat([w, s], f"{what} bbox")
        _lonlat([e, n], f"{what} bbox")
        if not (w < e and s < n):
            raise MapError(f"{what}: bbox {b!r} is empty or crosses the antimeridian (need west < east, south < north)")
        t = np.linspace(0.0, 1.0, 33)
        lon = np.concatenate([w + (e - w) * t, np.full(33, e), e - (e - w) * t, np.full(33, w)])
        lat = np.concatenate([np.full(33, s), s + (n - s) * t, np.full(33, n), n - (n - s) * t])
        return np.stack([lon, lat], -1), (w, s, e, n)
    if len(polygons) != 1:
        raise MapError(f"{what}: the bounds need a top-level 'bbox' or exactly one Polygon feature, found {len(polygons)} polygons")
    rings, where = polygons[0]
    if not isinstance(rings, list) or not rings or not isinstance(rings[0], list) or len(rings[0]) < 4:
        raise MapError(f"{where}: a Polygon needs an exterior ring of at least 4 positions")
    ring = np.array([_lonlat(p, f"{where} ring") for p in rings[0]])
    dense = np.concatenate([np.linspace(a, b, 17, endpoint=False) for a, b in zip(ring[:-1], ring[1:])] + [ring[-1:]])
    return dense, (ring[:, 0].min(), ring[:, 1].min(), ring[:, 0].max(), ring[:, 1].max())


def load_geojson(
    path, home: Home, *, require_home_inside: bool = True, earth: EarthModel = "wgs84"
) -> tuple[GaussianMixture, Placement]:
    """Read Gaussian components placed in lon/lat as a ``GaussianMixture`` in ``home``'s local NED."""
    path = Path(path)
    what = str(path)
    data = _read(path)
    frame = LocalFrame(home, earth)
    weights, lonlat, covs, polygons = [], [], [], []
    for k, feat in enumerate(data["features"]):
        where = f"{what}: feature {k}"
        if not isinstance(feat, dict) or feat.get("type") != "Feature" or not isinstance(feat.get("geometry"), dict):
            raise MapError(f"{where}: expected a Feature with a geometry")
        geom = feat["geometry"]
        props = feat.get("properties") or {}
        if not isinstance(props, dict):
            raise MapError(f"{where}: properties must be an object")
        if geom.get("type") == "Polygon":
            polygons.append((geom.get("coordinates"), where))
            continue
        if geom.get("type") != "Point":
            raise MapError(f"{where}: geometry {geom.get('type')!r} is not supported (Point components, one Polygon for bounds)")
        if "weight" not in props:
            raise MapError(f"{where}: properties need a 'weight'")
        w = _number(props["weight"], f"{where} weight")
        if w < 0:
            raise MapError(f"{where}: negative weight {w:g}")
        weights.append(w)
        lonlat.append(_lonlat(geom.get("coordinates"), where))
        covs.append(_spread(props, where))
    if not weights:
        raise MapError(f"{what}: no Point features (the mixture's components)")
    ring, source_bounds = _bounds_ring(data, polygons, what)
    ll = np.array(lonlat)
    means = frame.geodetic_to_ne(ll[:, 1], ll[:, 0])
    outline = frame.geodetic_to_ne(ring[:, 1], ring[:, 0])
    bounds = (outline[:, 0].min(), outline[:, 0].max(), outline[:, 1].min(), outline[:, 1].max())
    try:
        gm = GaussianMixture(weights, means, np.array(covs), bounds=tuple(float(b) for b in bounds))
    except MapError as exc:
        raise MapError(f"{what}: {str(exc).removeprefix('gaussian mixture: ')}") from exc
    distortion = frame.distortion(gm.bounds)
    inside, distance = check_home_inside(what, gm.bounds, home, require_home_inside)
    placement = Placement(
        path=what,
        home=home,
        crs="EPSG:4326",
        source_bounds=tuple(float(v) for v in source_bounds),  # type: ignore[arg-type]
        local_bounds=tuple(float(b) for b in gm.bounds),  # type: ignore[arg-type]
        resolution_m=None,
        max_projection_error_m=distortion.max_distance_error_m,
        max_area_scale_error=distortion.max_area_scale_error,
        home_inside=inside,
        distance_to_home_m=distance,
        earth=earth,
    )
    return gm, placement
