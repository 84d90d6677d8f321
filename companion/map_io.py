"""Reading uncertainty maps from files, with validation at the edge.

Formats (DESIGN.md, "File formats"):

* YAML ``type: gaussian_mixture`` with ``bounds`` and ``components`` (``weight``, ``mean``, and
  ``std`` [s_north, s_east] or ``cov`` [[.,.],[.,.]]);
* YAML ``type: grid`` with ``file:`` (a ``.npy``/``.npz``/``.csv`` beside it) and ``bounds:``;
* ``.npy`` values with a YAML of the same stem beside it giving ``bounds``;
* ``.npz`` with arrays ``values`` and ``bounds``;
* ``.csv`` whose first line is ``# bounds: north_min, north_max, east_min, east_max``.

Grid rows run along north, columns along east; ``bounds`` are the coordinates of the first and
last rows and columns, so the cell size is ``(north_max - north_min) / (rows - 1)`` and must
equal the east one. Every problem is a ``MapError`` whose message starts with the file name.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import yaml

from companion.errors import MapError
from companion.maps import GaussianMixture, GridMap, UncertaintyMap, _check_bounds

__all__ = ["load_map", "map_from_dict", "grid_from_bounds", "MAX_GRID_CELLS"]

MAX_GRID_CELLS = 25_000_000  # 5000 x 5000; larger rasters are refused rather than exhausting memory
MAX_COMPONENTS = 100_000


def grid_from_bounds(values, bounds, what: str = "grid") -> GridMap:
    """A ``GridMap`` whose first/last rows and columns lie on ``bounds``."""
    v = np.asarray(values)
    if v.ndim != 2:
        raise MapError(f"{what}: values must be a 2-D array, got shape {v.shape}")
    if v.size > MAX_GRID_CELLS:
        raise MapError(f"{what}: {v.shape[0]}x{v.shape[1]} cells is more than the {MAX_GRID_CELLS} allowed")
    if v.shape[0] < 4 or v.shape[1] < 4:
        raise MapError(f"{what}: need at least 4x4 cells, got {v.shape[0]}x{v.shape[1]}")
    b = _check_bounds(bounds, what)
    res_n = (b[1] - b[0]) / (v.shape[0] - 1)
    res_e = (b[3] - b[2]) / (v.shape[1] - 1)
    if not np.isclose(res_n, res_e, rtol=1e-6):
        raise MapError(
            f"{what}: cells are not square ({res_n:g} m along north, {res_e:g} m along east "
            f"for {v.shape[0]}x{v.shape[1]} values over bounds {list(b)})"
        )
    try:
        return GridMap(v.astype(float), (b[0], b[2]), res_n)
    except MapError as exc:
        raise MapError(f"{what}: {str(exc).removeprefix('grid map: ')}") from exc


def _number_list(value, n: int, what: str) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise MapError(f"{what}: expected a list of {n} numbers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MapError(f"{what}: expected numbers, got {v!r}")
        out.append(float(v))
    return out


def _mixture_from_dict(data: dict, what: str) -> GaussianMixture:
    unknown = set(data) - {"type", "bounds", "components"}
    if unknown:
        raise MapError(f"{what}: unknown key {sorted(unknown)[0]!r} (known: type, bounds, components)")
    comps = data.get("components")
    if not isinstance(comps, list) or not comps:
        raise MapError(f"{what}: 'components' must be a non-empty list")
    if len(comps) > MAX_COMPONENTS:
        raise MapError(f"{what}: {len(comps)} components is more than the {MAX_COMPONENTS} allowed")
    weights, means, covs = [], [], []
    for n, comp in enumerate(comps):
        where = f"{what}: component {n}"
        if not isinstance(comp, dict):
            raise MapError(f"{where}: expected a mapping with weight, mean and std or cov")
        unknown = set(comp) - {"weight", "mean", "std", "cov"}
        if unknown:
            raise MapError(f"{where}: unknown key {sorted(unknown)[0]!r}")
        if "weight" not in comp or "mean" not in comp:
            raise MapError(f"{where}: needs 'weight' and 'mean'")
        w = comp["weight"]
        if isinstance(w, bool) or not isinstance(w, (int, float)):
            raise MapError(f"{where}: weight must be a number, got {w!r}")
        weights.append(float(w))
        means.append(_number_list(comp["mean"], 2, f"{where} mean"))
        if ("std" in comp) == ("cov" in comp):
            raise MapError(f"{where}: give exactly one of 'std' or 'cov'")
        if "std" in comp:
            s = _number_list(comp["std"], 2, f"{where} std")
            if not all(np.isfinite(s)) or min(s) <= 0:
                raise MapError(f"{where}: std must be positive and finite, got {s}")
            covs.append([[s[0] ** 2, 0.0], [0.0, s[1] ** 2]])
        else:
            c = comp["cov"]
            if not isinstance(c, list) or len(c) != 2:
                raise MapError(f"{where}: cov must be a 2x2 list, got {c!r}")
            covs.append([_number_list(row, 2, f"{where} cov") for row in c])
    bounds = data.get("bounds")
    if bounds is not None:
        bounds = _number_list(bounds, 4, f"{what}: bounds")
    try:
        return GaussianMixture(weights, means, covs, bounds)
    except MapError as exc:
        raise MapError(f"{what}: {str(exc).removeprefix('gaussian mixture: ')}") from exc


def map_from_dict(data, what: str = "map", base_dir: Path | None = None) -> UncertaintyMap:
    """Build a map from a parsed YAML document (``what`` names it in error messages)."""
    if not isinstance(data, dict):
        raise MapError(f"{what}: expected a mapping with 'type', got {type(data).__name__}")
    kind = data.get("type")
    if kind == "gaussian_mixture":
        return _mixture_from_dict(data, what)
    if kind == "grid":
        unknown = set(data) - {"type", "bounds", "file"}
        if unknown:
            raise MapError(f"{what}: unknown key {sorted(unknown)[0]!r} (known: type, bounds, file)")
        if not isinstance(data.get("file"), str):
            raise MapError(f"{what}: a grid map needs 'file:' naming a .npy, .npz or .csv file")
        if "bounds" not in data:
            raise MapError(f"{what}: a grid map needs 'bounds: [north_min, north_max, east_min, east_max]'")
        target = (base_dir or Path(".")) / data["file"]
        values = _read_grid_values(target)
        return grid_from_bounds(values, _number_list(data["bounds"], 4, f"{what}: bounds"), str(target))
    raise MapError(f"{what}: 'type' must be gaussian_mixture or grid, got {kind!r}")


def _read_npy(path: Path) -> np.ndarray:
    try:
        with open(path, "rb") as f:
            major, _minor = np.lib.format.read_magic(f)
            read_header = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
            shape, _, dtype = read_header(f)
        cells = int(np.prod(shape, dtype=np.float64)) if shape else 1
        if cells > MAX_GRID_CELLS:
            raise MapError(f"{path}: {'x'.join(map(str, shape))} values is more than the {MAX_GRID_CELLS} cells allowed")
        if dtype.hasobject:
            raise MapError(f"{path}: holds Python objects, not numbers")
        return np.load(path, allow_pickle=False)
    except MapError:
        raise
    except (ValueError, OSError, EOFError, MemoryError) as exc:
        raise MapError(f"{path}: not a readable .npy array ({exc})") from exc


def _read_csv(path: Path) -> tuple[np.ndarray, list[float] | None]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise MapError(f"{path}: not a text CSV file") from exc
    lines = text.splitlines()
    bounds = None
    if lines and lines[0].lstrip().startswith("#"):
        head = lines[0].lstrip("# \t")
        if head.startswith("bounds:"):
            try:
                bounds = [float(v) for v in head[len("bounds:") :].replace(",", " ").split()]
            except ValueError as exc:
                raise MapError(f"{path}: first line '# bounds: ...' must hold 4 numbers") from exc
    try:
        values = np.loadtxt(io.StringIO(text), delimiter=",", comments="#", ndmin=2)
    except ValueError as exc:
        raise MapError(f"{path}: not a CSV grid of numbers ({exc})") from exc
    return values, bounds


def _read_grid_values(path: Path) -> np.ndarray:
    if not path.is_file():
        raise MapError(f"{path}: no such map file")
    suffix = path.suffix.lower()
    if suffix == ".npy":
        return _read_npy(path)
    if suffix == ".csv":
        return _read_csv(path)[0]
    if suffix == ".npz":
        return _read_npz(path)[0]
    raise MapError(f"{path}: grid file must be .npy, .npz or .csv")


def _read_npz(path: Path):
    try:
        with np.load(path, allow_pickle=False) as z:
            if "values" not in z:
                raise MapError(f"{path}: .npz map needs an array named 'values'")
            values = z["values"]
            bounds = z["bounds"] if "bounds" in z else None
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise MapError(f"{path}: not a readable .npz archive ({exc})") from exc
    return values, bounds


def _read_yaml(path: Path):
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise MapError(f"{path}: not a text YAML file") from exc
    if not text.strip():
        raise MapError(f"{path}: the file is empty")
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MapError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from exc


def load_map(path) -> UncertaintyMap:
    """Read and validate a map file; raises ``MapError`` naming the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise MapError(f"{path}: no such map file")
    suffix = path.suffix.lower()
    try:
        if suffix in (".yaml", ".yml"):
            return map_from_dict(_read_yaml(path), str(path), path.parent)
        if suffix == ".npy":
            side = next((p for p in (path.with_suffix(".yaml"), path.with_suffix(".yml")) if p.is_file()), None)
            if side is None:
                raise MapError(f"{path}: a .npy grid needs {path.with_suffix('.yaml').name} beside it with its bounds")
            meta = _read_yaml(side)
            if not isinstance(meta, dict) or "bounds" not in meta:
                raise MapError(f"{side}: needs 'bounds: [north_min, north_max, east_min, east_max]'")
            return grid_from_bounds(_read_npy(path), _number_list(meta["bounds"], 4, f"{side}: bounds"), str(path))
        if suffix == ".npz":
            values, bounds = _read_npz(path)
            if bounds is None:
                raise MapError(f"{path}: .npz map needs an array named 'bounds'")
            return grid_from_bounds(values, np.asarray(bounds, dtype=float).reshape(-1), str(path))
        if suffix == ".csv":
            values, bounds = _read_csv(path)
            if bounds is None:
                raise MapError(f"{path}: a CSV grid needs a first line '# bounds: north_min, north_max, east_min, east_max'")
            return grid_from_bounds(values, bounds, str(path))
    except OSError as exc:
        raise MapError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    raise MapError(f"{path}: unknown map format {suffix or '(no extension)'} (use .yaml, .npy, .npz or .csv)")
