"""Reading uncertainty maps from files, with validation and limits at the edge.

Formats (DESIGN.md, "File formats"):

* YAML ``type: gaussian_mixture`` with ``bounds`` and ``components`` (``weight``, ``mean``, and
  ``std`` [s_north, s_east] or ``cov`` [[.,.],[.,.]]);
* YAML ``type: grid`` with ``file:`` (a ``.npy``/``.npz``/``.csv`` beside it) and ``bounds:``;
* ``.npy`` values with a YAML of the same stem beside it giving ``bounds``;
* ``.npz`` with arrays ``values`` and ``bounds``;
* ``.csv`` whose first line is ``# bounds: north_min, north_max, east_min, east_max``.

Grid rows run along north, columns along east; ``bounds`` are the coordinates of the first and
last rows and columns, so the cell size is ``(north_max - north_min) / (rows - 1)`` and must
equal the east one. Every read is bounded by ``MapLimits`` (regular files only, size, parse
time, YAML depth and aliases, components, cells) and every map passes ``check_map``'s
numerical checks. Every problem is a ``MapError`` whose message starts with the file name.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from companion.errors import MapError
from companion.maps.base import UncertaintyMap, check_bounds
from companion.maps.checks import check_map
from companion.maps.grid import GridMap
from companion.maps.limits import MapLimits
from companion.maps.mixture import GaussianMixture
from companion.maps.readers import parse_csv, parse_npy, parse_npz, read_npz
from mavwire.safefile import FileStamp, read_regular_file, short
from mavwire.yamlsafe import load_yaml_text

__all__ = ["load_map", "load_map_stamped", "parse_map", "map_from_dict", "grid_from_bounds", "MAX_GRID_CELLS"]

MAX_GRID_CELLS = MapLimits().max_grid_cells
_SUFFIXES = (".yaml", ".yml", ".npy", ".npz", ".csv")


class _Deadline:
    """The parse-time limit of one read (``MapLimits.parse_timeout_s``)."""

    def __init__(self, limits: MapLimits, what: str):
        self.end = time.monotonic() + limits.parse_timeout_s
        self.limits, self.what = limits, what

    def check(self, stage: str) -> None:
        if time.monotonic() > self.end:
            raise MapError(f"{self.what}: {stage} took longer than the {self.limits.parse_timeout_s:g} s allowed")


def grid_from_bounds(values, bounds, what: str = "grid", limits: MapLimits | None = None) -> GridMap:
    """A ``GridMap`` whose first/last rows and columns lie on ``bounds``."""
    limits = limits or MapLimits()
    v = np.asarray(values)
    if v.ndim != 2:
        raise MapError(f"{what}: values must be a 2-D array, got shape {v.shape}")
    if v.size > limits.max_grid_cells:
        raise MapError(f"{what}: {v.shape[0]}x{v.shape[1]} cells is more than the {limits.max_grid_cells} allowed")
    if v.shape[0] < 4 or v.shape[1] < 4:
        raise MapError(f"{what}: need at least 4x4 cells, got {v.shape[0]}x{v.shape[1]}")
    if v.dtype.kind not in "iuf":
        raise MapError(f"{what}: values must be real numbers, got {v.dtype.name}")
    b = check_bounds(bounds, what)
    res_n = (b[1] - b[0]) / (v.shape[0] - 1)
    res_e = (b[3] - b[2]) / (v.shape[1] - 1)
    if not np.isclose(res_n, res_e, rtol=1e-6):
        raise MapError(
            f"{what}: cells are not square ({res_n:g} m along north, {res_e:g} m along east "
            f"for {v.shape[0]}x{v.shape[1]} values over bounds {list(b)})"
        )
    try:
        return GridMap(v, (b[0], b[2]), res_n)  # GridMap takes its own float copy
    except MapError as exc:
        raise MapError(f"{what}: {str(exc).removeprefix('grid map: ')}") from None


def _number_list(value, n: int, what: str) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise MapError(f"{what}: expected a list of {n} numbers, got {short(value)}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MapError(f"{what}: expected numbers, got {short(v)}")
        out.append(float(v))
    return out


def _bounds_array(bounds, what: str) -> list[float]:
    arr = np.asarray(bounds).reshape(-1)
    if arr.dtype.kind not in "iuf" or arr.size != 4:
        raise MapError(f"{what}: bounds must be 4 numbers [north_min, north_max, east_min, east_max]")
    return [float(x) for x in arr]


def _component(comp, where: str):
    if not isinstance(comp, dict):
        raise MapError(f"{where}: expected a mapping with weight, mean and std or cov")
    unknown = set(map(str, comp)) - {"weight", "mean", "std", "cov"}
    if unknown:
        raise MapError(f"{where}: unknown key {short(sorted(unknown)[0])}")
    if "weight" not in comp or "mean" not in comp:
        raise MapError(f"{where}: needs 'weight' and 'mean'")
    w = comp["weight"]
    if isinstance(w, bool) or not isinstance(w, (int, float)):
        raise MapError(f"{where}: weight must be a number, got {short(w)}")
    mean = _number_list(comp["mean"], 2, f"{where} mean")
    if ("std" in comp) == ("cov" in comp):
        raise MapError(f"{where}: give exactly one of 'std' or 'cov'")
    if "std" in comp:
        s = _number_list(comp["std"], 2, f"{where} std")
        if not all(np.isfinite(s)) or min(s) <= 0:
            raise MapError(f"{where}: std must be positive and finite, got {s}")
        cov = [[s[0] ** 2, 0.0], [0.0, s[1] ** 2]]
    else:
        c = comp["cov"]
        if not isinstance(c, list) or len(c) != 2:
            raise MapError(f"{where}: cov must be a 2x2 list, got {short(c)}")
        cov = [_number_list(row, 2, f"{where} cov") for row in c]
    return float(w), mean, cov


def _mixture_from_dict(data: dict, what: str, limits: MapLimits) -> GaussianMixture:
    unknown = set(map(str, data)) - {"type", "bounds", "components"}
    if unknown:
        raise MapError(f"{what}: unknown key {short(sorted(unknown)[0])} (known: type, bounds, components)")
    comps = data.get("components")
    if not isinstance(comps, list) or not comps:
        raise MapError(f"{what}: 'components' must be a non-empty list")
    if len(comps) > limits.max_components:
        raise MapError(f"{what}: {len(comps)} components is more than the {limits.max_components} allowed (maps.max_components)")
    parts = [_component(comp, f"{what}: component {n}") for n, comp in enumerate(comps)]
    weights, means, covs = zip(*parts)
    bounds = data.get("bounds")
    if bounds is not None:
        bounds = _number_list(bounds, 4, f"{what}: bounds")
    try:
        return GaussianMixture(list(weights), list(means), list(covs), bounds)
    except MapError as exc:
        raise MapError(f"{what}: {str(exc).removeprefix('gaussian mixture: ')}") from None


def map_from_dict(data, what: str = "map", base_dir: Path | None = None, limits: MapLimits | None = None) -> UncertaintyMap:
    """Build a map from a parsed YAML document (``what`` names it in error messages)."""
    limits = limits or MapLimits()
    if not isinstance(data, dict):
        raise MapError(f"{what}: expected a mapping with 'type', got {type(data).__name__}")
    kind = data.get("type")
    if kind == "gaussian_mixture":
        return _mixture_from_dict(data, what, limits)
    if kind == "grid":
        unknown = set(map(str, data)) - {"type", "bounds", "file"}
        if unknown:
            raise MapError(f"{what}: unknown key {short(sorted(unknown)[0])} (known: type, bounds, file)")
        if not isinstance(data.get("file"), str):
            raise MapError(f"{what}: a grid map needs 'file:' naming a .npy, .npz or .csv file")
        if "bounds" not in data:
            raise MapError(f"{what}: a grid map needs 'bounds: [north_min, north_max, east_min, east_max]'")
        target = (base_dir or Path(".")) / data["file"]
        try:
            values = _grid_values(target, limits)
            return grid_from_bounds(values, _number_list(data["bounds"], 4, f"{what}: bounds"), str(target), limits)
        except MapError as exc:
            raise MapError(f"{what}: file: {exc}") from None
    raise MapError(f"{what}: 'type' must be gaussian_mixture or grid, got {short(kind)}")


def _read(path: Path, limits: MapLimits, text: bool) -> tuple[bytes, FileStamp]:
    return read_regular_file(path, limits.max_text_bytes if text else limits.max_file_bytes, str(path), MapError)


def _grid_values(path: Path, limits: MapLimits) -> np.ndarray:
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".npz", ".csv"):
        raise MapError(f"{path}: grid file must be .npy, .npz or .csv")
    if not path.exists():
        raise MapError(f"{path}: no such map file")
    data, _ = _read(path, limits, suffix == ".csv")
    if suffix == ".npy":
        return parse_npy(data, str(path), limits)
    if suffix == ".csv":
        return parse_csv(data, str(path), limits)[0]
    return parse_npz(data, str(path), limits)[0]


def _yaml(data: bytes, what: str, limits: MapLimits):
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise MapError(f"{what}: not a text YAML file") from None
    if not text.strip():
        raise MapError(f"{what}: the file is empty")
    return load_yaml_text(text, what, limits.yaml(), MapError)


def parse_map(data: bytes, path, limits: MapLimits | None = None) -> UncertaintyMap:
    """The map in ``data``, the bytes of the file ``path`` (its suffix gives the format).

    Files a map refers to (a grid YAML's ``file:``, a ``.npy``'s bounds YAML) are read within
    the same limits. Raises ``MapError`` naming the file, whatever went wrong."""
    limits = limits or MapLimits()
    path = Path(path)
    what = str(path)
    deadline = _Deadline(limits, what)
    suffix = path.suffix.lower()
    try:
        with np.errstate(all="ignore"):  # overflows are refused by the checks, never printed
            return _parse(data, path, what, suffix, limits, deadline)
    except MapError:
        raise
    except RecursionError:
        raise MapError(f"{what}: refused: nested too deeply") from None
    except MemoryError:
        raise MapError(f"{what}: refused: too large to hold in memory") from None
    except Exception as exc:  # a parser's surprise is still a refused map, never a traceback
        raise MapError(f"{what}: not a readable map ({type(exc).__name__}: {' '.join(str(exc).split())[:120]})") from None


def _parse(data: bytes, path: Path, what: str, suffix: str, limits: MapLimits, deadline: _Deadline) -> UncertaintyMap:
    """Parse by format, then run the numerical checks, within the deadline."""
    if suffix in (".yaml", ".yml"):
        umap = map_from_dict(_yaml(data, what, limits), what, path.parent, limits)
    elif suffix == ".npy":
        values = parse_npy(data, what, limits)
        side = next((p for p in (path.with_suffix(".yaml"), path.with_suffix(".yml")) if p.exists()), None)
        if side is None:
            raise MapError(f"{path}: a .npy grid needs {path.with_suffix('.yaml').name} beside it with its bounds")
        meta = _yaml(_read(side, limits, True)[0], str(side), limits)
        if not isinstance(meta, dict) or "bounds" not in meta:
            raise MapError(f"{side}: needs 'bounds: [north_min, north_max, east_min, east_max]'")
        umap = grid_from_bounds(values, _number_list(meta["bounds"], 4, f"{side}: bounds"), what, limits)
    elif suffix == ".npz":
        values, bounds, version = read_npz(data, what, limits)
        if bounds is None:
            raise MapError(f"{path}: .npz map needs an array named 'bounds'")
        umap = grid_from_bounds(values, _bounds_array(bounds, what), what, limits)
        umap.version = version
    elif suffix == ".csv":
        values, bounds = parse_csv(data, what, limits)
        if bounds is None:
            raise MapError(f"{path}: a CSV grid needs a first line '# bounds: north_min, north_max, east_min, east_max'")
        umap = grid_from_bounds(values, bounds, what, limits)
    else:
        raise MapError(f"{path}: unknown map format {suffix or '(no extension)'} (use .yaml, .npy, .npz or .csv)")
    deadline.check("reading the map")
    check_map(umap, what, limits)
    deadline.check("checking the map")
    return umap


def load_map_stamped(path, limits: MapLimits | None = None) -> tuple[UncertaintyMap, FileStamp]:
    """Read, parse and check a map file; returns the map and the ``FileStamp`` of what was read."""
    limits = limits or MapLimits()
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        raise MapError(f"{path}: unknown map format {suffix or '(no extension)'} (use .yaml, .npy, .npz or .csv)")
    if not path.exists() and not path.is_symlink():
        raise MapError(f"{path}: no such map file")
    data, stamp = _read(path, limits, suffix in (".yaml", ".yml", ".csv"))
    umap = parse_map(data, path, limits)
    return umap, stamp


def load_map(path, limits: MapLimits | None = None) -> UncertaintyMap:
    """Read and validate a map file; raises ``MapError`` naming the file and the problem.

    The returned map's ``file_stamp`` records the identity and digest of the bytes read."""
    umap, stamp = load_map_stamped(path, limits)
    if isinstance(umap, (GridMap, GaussianMixture)):
        umap.file_stamp = stamp
    return umap
