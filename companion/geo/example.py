"""The shipped real-place example: synthetic wildfire risk over Topanga Canyon (California).

Topanga Canyon cuts through the chaparral of the Santa Monica Mountains north-west of Los
Angeles and has burned again and again; the example covers 1 km x 1 km around Topanga
(about 34.0936 N, 118.6017 W), on a 10 m grid in WGS84 / UTM zone 11N (EPSG:32611). The risk is
made up but deterministic: a band along a curving canyon floor (the vegetated bottom), three
hot spots (road turnouts, where fires start), and a faint background. The same hot spots as a
GeoJSON mixture (Point features with ``weight`` and ``std_m``, the raster's ``bbox``) sit beside
it. Regenerate both with ``python -m companion.geo.example configs/geo``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pyproj
import rasterio
from affine import Affine

__all__ = [
    "EXAMPLE_LAT_DEG", "EXAMPLE_LON_DEG", "EXAMPLE_CRS", "RASTER_NAME", "GEOJSON_NAME",
    "example_raster", "example_geojson", "write_example", "main",
]

EXAMPLE_LAT_DEG = 34.0936
EXAMPLE_LON_DEG = -118.6017
EXAMPLE_CRS = "EPSG:32611"
RASTER_NAME = "topanga_canyon_risk.tif"
GEOJSON_NAME = "topanga_canyon_hotspots.geojson"
_PIXEL_M = 10.0
_PIXELS = 100  # 1 km across
# (north, east) offsets from the centre in metres, std in metres, peak risk
_HOT_SPOTS = ((-250.0, 120.0, 40.0, 1.0), (180.0, -60.0, 60.0, 0.8), (320.0, 200.0, 35.0, 0.7))


def _utm_centre() -> tuple[float, float]:
    to_utm = pyproj.Transformer.from_crs("EPSG:4326", EXAMPLE_CRS, always_xy=True)
    xc, yc = to_utm.transform(EXAMPLE_LON_DEG, EXAMPLE_LAT_DEG)
    return round(xc / _PIXEL_M) * _PIXEL_M, round(yc / _PIXEL_M) * _PIXEL_M


def example_raster() -> tuple[np.ndarray, Affine]:
    """Risk values (rows from the north) and the UTM geotransform of the example."""
    xc, yc = _utm_centre()
    half = _PIXELS * _PIXEL_M / 2.0
    transform = Affine(_PIXEL_M, 0.0, xc - half, 0.0, -_PIXEL_M, yc + half)
    offsets = (np.arange(_PIXELS) + 0.5) * _PIXEL_M - half
    east, north = np.meshgrid(offsets, -offsets)  # row 0 is the northmost
    floor_east = 60.0 * np.sin(2.0 * np.pi * north / 800.0)  # the canyon floor meanders
    risk = 0.05 + 0.5 * np.exp(-(((east - floor_east) / 150.0) ** 2))
    for n0, e0, s, peak in _HOT_SPOTS:
        risk += peak * np.exp(-0.5 * ((north - n0) ** 2 + (east - e0) ** 2) / s**2)
    return risk.astype(np.float32), transform


def example_geojson() -> dict:
    """The hot spots as a GeoJSON mixture: weight = the spot's mass (peak x 2 pi s^2), std_m = s."""
    xc, yc = _utm_centre()
    to_lonlat = pyproj.Transformer.from_crs(EXAMPLE_CRS, "EPSG:4326", always_xy=True)
    half = _PIXELS * _PIXEL_M / 2.0
    west, south = to_lonlat.transform(xc - half, yc - half)
    east, north = to_lonlat.transform(xc + half, yc + half)
    features = []
    for n0, e0, s, peak in _HOT_SPOTS:
        lon, lat = to_lonlat.transform(xc + e0, yc + n0)
        features.append({
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [round(lon, 7), round(lat, 7)]},
            "properties": {"weight": round(peak * 2.0 * math.pi * s * s, 3), "std_m": s},
        })
    bbox = [round(west, 7), round(south, 7), round(east, 7), round(north, 7)]
    return {"type": "FeatureCollection", "bbox": bbox, "features": features}


def write_example(folder) -> tuple[Path, Path]:
    """Write the example GeoTIFF (about 26 kB) and GeoJSON into ``folder``; returns both paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / GEOJSON_NAME).write_text(json.dumps(example_geojson(), indent=1) + "\n")
    path = folder / RASTER_NAME
    risk, transform = example_raster()
    profile = dict(
        driver="GTiff", width=_PIXELS, height=_PIXELS, count=1, dtype="float32", crs=EXAMPLE_CRS,
        transform=transform, compress="deflate", predictor=3,
    )
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(risk, 1)
        dst.update_tags(DESCRIPTION="synthetic wildfire risk over Topanga Canyon, CA (companion.geo.example)")
    return path, folder / GEOJSON_NAME


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m companion.geo.example OUT_FOLDER", file=sys.stderr)
        return 2
    for path in write_example(args[0]):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
