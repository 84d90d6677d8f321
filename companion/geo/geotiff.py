"""A GeoTIFF risk raster in any CRS -> a ``GridMap`` in the home's local NED frame.

Read with rasterio; every grid node of the local (north, east) grid is carried back exactly to
the source CRS with pyproj and sampled bilinearly between pixel centres (so a rotated or sheared
geotransform is handled like any other affine one). The cell size is the source's ground
sampling distance (the shorter pixel side on the ground at the raster's centre, to 3 significant
digits) unless
``resolution_m`` is given; a cell of two or more source pixels averages them first. Nodata
pixels read as 0 and are counted; local nodes outside the source's footprint are 0 and counted.
Every problem is a ``MapError`` whose message starts with the file name.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pyproj
import rasterio
import rasterio.errors
from affine import Affine

from companion.errors import MapError
from companion.geo.frames import EarthModel, Home, LocalFrame
from companion.geo.placement import Placement, check_home_inside
from companion.geo.resample import bilinear_at_pixels, block_average
from companion.maps import GridMap

__all__ = ["load_geotiff", "DEFAULT_MAX_CELLS", "check_crs"]

DEFAULT_MAX_CELLS = 25_000_000  # source pixels and local cells alike (5000 x 5000)
_CHUNK = 1 << 18  # nodes transformed at once
_EARTH_RADIUS_RANGE_M = (6.30e6, 6.45e6)


def check_crs(crs_input, what: str) -> pyproj.CRS:
    """A geographic or projected CRS on the Earth, else a ``MapError`` naming ``what``."""
    try:
        crs = pyproj.CRS.from_user_input(crs_input)
    except pyproj.exceptions.CRSError as exc:
        raise MapError(f"{what}: unknown CRS {str(crs_input)[:80]!r} ({exc})") from exc
    if not (crs.is_geographic or crs.is_projected):
        raise MapError(
            f"{what}: CRS {crs.name!r} ({crs.type_name}) is neither geographic nor projected (need lat/lon, UTM, Web Mercator, ...)"
        )
    ellipsoid = crs.ellipsoid
    if ellipsoid is None or not _EARTH_RADIUS_RANGE_M[0] <= ellipsoid.semi_major_metre <= _EARTH_RADIUS_RANGE_M[1]:
        raise MapError(f"{what}: CRS {crs.name!r} is not on the Earth (ellipsoid {getattr(ellipsoid, 'name', None)!r})")
    return crs


def _open(path: Path):
    if not path.is_file():
        raise MapError(f"{path}: no such file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            return rasterio.open(path)
    except rasterio.errors.RasterioIOError as exc:
        raise MapError(f"{path}: not a readable GeoTIFF ({str(exc).splitlines()[0][:120]})") from exc


def _georeference(src, what: str) -> tuple[pyproj.CRS, Affine]:
    gcps, _ = src.gcps
    if src.crs is None and not gcps:
        raise MapError(f"{what}: no CRS (the raster is not georeferenced)")
    transform = src.transform
    if transform.is_identity:
        if gcps:
            raise MapError(f"{what}: georeferenced by ground control points only; warp it to a geotransform first (gdalwarp)")
        raise MapError(f"{what}: no geotransform (the raster is not georeferenced)")
    if src.crs is None:
        raise MapError(f"{what}: no CRS (the raster is not georeferenced)")
    if not all(math.isfinite(c) for c in transform[:6]) or abs(transform.determinant) < 1e-300:
        raise MapError(f"{what}: degenerate geotransform {tuple(transform[:6])}")
    return check_crs(src.crs.to_wkt(), what), transform


def _read_band(src, band: int | None, max_cells: int, what: str) -> tuple[np.ndarray, int]:
    if src.width * src.height > max_cells:
        raise MapError(f"{what}: {src.width}x{src.height} pixels is more than the {max_cells} allowed (max_cells)")
    if band is None:
        if src.count != 1:
            raise MapError(f"{what}: {src.count} bands; say which one is the risk (band=1..{src.count})")
        band = 1
    if not 1 <= band <= src.count:
        raise MapError(f"{what}: band {band} does not exist (the raster has {src.count} band(s))")
    if np.dtype(src.dtypes[band - 1]).kind == "c":
        raise MapError(f"{what}: band {band} is complex ({src.dtypes[band - 1]}); a risk map is real")
    values = src.read(band).astype(float)
    nodata = src.read_masks(band) == 0
    values[nodata] = 0.0
    bad = ~np.isfinite(values)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise MapError(f"{what}: pixel (row {r}, col {c}) is {values[r, c]} and no nodata value covers it")
    if (values < 0).any():
        r, c = np.argwhere(values < 0)[0]
        raise MapError(f"{what}: negative value {values[r, c]:g} at pixel (row {r}, col {c})")
    return values, int(nodata.sum())


def _source_bounds(transform: Affine, width: int, height: int) -> tuple[float, float, float, float]:
    """(left, bottom, right, top) of the raster's corners in its CRS."""
    x, y = transform @ (np.array([0.0, width, width, 0.0]), np.array([0.0, 0.0, height, height]))
    return float(x.min()), float(y.min()), float(x.max()), float(y.max())


def _pixel_hull(width: int, height: int, per_edge: int = 33) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates along the boundary of the pixel centres' hull."""
    s = np.linspace(0.0, 1.0, per_edge)
    c0, c1, r0, r1 = 0.5, width - 0.5, 0.5, height - 0.5
    cols = np.concatenate([c0 + (c1 - c0) * s, np.full(per_edge, c1), c1 - (c1 - c0) * s, np.full(per_edge, c0)])
    rows = np.concatenate([np.full(per_edge, r0), r0 + (r1 - r0) * s, np.full(per_edge, r1), r1 - (r1 - r0) * s])
    return cols, rows


def _to_local(to_local: pyproj.Transformer, transform: Affine, cols, rows, what: str) -> np.ndarray:
    """Pixel coordinates -> local (north, east); refuses points the projection cannot carry."""
    x, y = transform @ (np.asarray(cols, float), np.asarray(rows, float))
    east, north = to_local.transform(x, y)
    ne = np.stack([np.asarray(north, float), np.asarray(east, float)], axis=-1)
    if not np.all(np.isfinite(ne)):
        raise MapError(f"{what}: part of the raster lies outside the valid domain of its CRS or of the local frame")
    return ne


def _ground_sampling_distance(to_local, transform: Affine, width: int, height: int, what: str) -> float:
    c, r = width / 2.0, height / 2.0
    ne = _to_local(to_local, transform, [c, c + 1.0, c], [r, r, r + 1.0], what)
    return float(min(np.hypot(*(ne[1] - ne[0])), np.hypot(*(ne[2] - ne[0]))))


def _node_axis(lo: float, hi: float, res: float) -> np.ndarray:
    """Nodes at whole multiples of ``res`` inside [lo, hi] (so home sits on a node line)."""
    first, last = math.ceil(lo / res - 1e-9), math.floor(hi / res + 1e-9)
    return res * np.arange(first, last + 1, dtype=float)


def _sample_nodes(values, inverse: Affine, to_source, north, east) -> tuple[np.ndarray, int]:
    """Values at the local nodes (north x east), and how many nodes fell outside the raster."""
    grid = np.empty((north.size, east.size))
    outside = 0
    rows_per_chunk = max(1, _CHUNK // east.size)
    for i0 in range(0, north.size, rows_per_chunk):
        nn, ee = np.meshgrid(north[i0 : i0 + rows_per_chunk], east, indexing="ij")
        x, y = to_source.transform(ee, nn)
        col, row = inverse @ (np.asarray(x, float), np.asarray(y, float))
        ok = np.isfinite(col) & np.isfinite(row)
        sample, inside = bilinear_at_pixels(values, np.where(ok, col, -1.0), np.where(ok, row, -1.0))
        grid[i0 : i0 + nn.shape[0]] = sample
        outside += int((~inside).sum())
    return grid, outside


def load_geotiff(
    path,
    home: Home,
    *,
    require_home_inside: bool = True,
    band: int | None = None,
    resolution_m: float | None = None,
    max_cells: int = DEFAULT_MAX_CELLS,
    max_projection_error_m: float | None = None,
    earth: EarthModel = "wgs84",
) -> tuple[GridMap, Placement]:
    """Read a GeoTIFF (any Earth CRS) as a ``GridMap`` in ``home``'s local NED frame.

    ``band`` (1-based) may be left out for a single-band raster.

    ``max_projection_error_m`` defaults to half a cell; a map whose distortion exceeds it (far
    from home) is refused.
    """
    path = Path(path)
    what = str(path)
    if resolution_m is not None and not (isinstance(resolution_m, (int, float)) and math.isfinite(resolution_m) and resolution_m > 0):
        raise MapError(f"{what}: resolution_m must be a positive number, got {resolution_m!r}")
    for name, value in (("max_cells", max_cells), ("max_projection_error_m", max_projection_error_m)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0):
            raise MapError(f"{what}: {name} must be a positive number, got {value!r}")
    frame = LocalFrame(home, earth)
    with _open(path) as src:
        try:
            crs, transform = _georeference(src, what)
            values, nodata_cells = _read_band(src, band, max_cells, what)
        except rasterio.errors.RasterioError as exc:
            raise MapError(f"{what}: unreadable raster data ({str(exc).splitlines()[0][:120]})") from exc
        crs_name = src.crs.to_string()
        source_bounds = _source_bounds(transform, src.width, src.height)
    height, width = values.shape
    to_local = pyproj.Transformer.from_crs(crs, frame.crs, always_xy=True)
    to_source = pyproj.Transformer.from_crs(frame.crs, crs, always_xy=True)
    hull = _to_local(to_local, transform, *_pixel_hull(width, height), what)
    gsd = _ground_sampling_distance(to_local, transform, width, height, what)
    res = float(resolution_m) if resolution_m is not None else float(f"{gsd:.3g}")  # e.g. 2.0006 m -> 2 m
    north = _node_axis(hull[:, 0].min(), hull[:, 0].max(), res)
    east = _node_axis(hull[:, 1].min(), hull[:, 1].max(), res)
    if north.size < 4 or east.size < 4:
        raise MapError(f"{what}: covers only {north.size}x{east.size} cells of {res:.3g} m (need at least 4x4)")
    if north.size * east.size > max_cells:
        raise MapError(
            f"{what}: {north.size}x{east.size} local cells of {res:.3g} m is more than the {max_cells} allowed"
            f" (max_cells); pass a larger resolution_m"
        )
    bounds = (float(north[0]), float(north[-1]), float(east[0]), float(east[-1]))
    # Cheap refusals first: too far for the frame, or home outside the map.
    distortion = frame.distortion(bounds)
    limit = 0.5 * res if max_projection_error_m is None else float(max_projection_error_m)
    if distortion.max_distance_error_m > limit:
        raise MapError(
            f"{what}: projection error {distortion.max_distance_error_m:.3g} m over the map exceeds"
            f" {limit:.3g} m (max_projection_error_m); the map is too far from home for a local frame"
        )
    inside, distance = check_home_inside(what, bounds, home, require_home_inside)
    k = int(math.floor(res / gsd + 1e-9))
    if k >= 2:
        values = block_average(values, k)
        transform = transform @ Affine.scale(k)
    grid, outside = _sample_nodes(values, ~transform, to_source, north, east)
    try:
        grid_map = GridMap(grid, (north[0], east[0]), res)
    except MapError as exc:
        raise MapError(f"{what}: {str(exc).removeprefix('grid map: ')}") from exc
    placement = Placement(
        path=what,
        home=home,
        crs=crs_name,
        source_bounds=source_bounds,  # type: ignore[arg-type]
        local_bounds=bounds,
        resolution_m=res,
        max_projection_error_m=distortion.max_distance_error_m,
        max_area_scale_error=distortion.max_area_scale_error,
        home_inside=inside,
        distance_to_home_m=distance,
        earth=earth,
        nodata_cells=nodata_cells,
        filled_cells=outside,
    )
    return grid_map, placement
