"""Grid arrays from the bytes of ``.npy``, ``.npz`` and ``.csv`` files, within ``MapLimits``.

Only real numbers are accepted (integer or floating dtypes): strings, complex numbers,
booleans, Python objects, raw bytes and structured arrays are refused; headers claiming more
cells than allowed are refused before any array is allocated; ``.npz`` members are checked
against their declared sizes before decompression (a zip bomb stops at the limit).
Every problem is a ``MapError`` whose message starts with ``what`` (the file).
"""

from __future__ import annotations

import io
import zipfile
import zlib

import numpy as np

from companion.errors import MapError
from companion.maps.limits import MapLimits

__all__ = ["parse_npy", "parse_npz", "read_npz", "parse_csv"]

_NUMERIC_KINDS = "iuf"
_KIND_NAMES = {"c": "complex numbers", "U": "strings", "S": "byte strings", "O": "Python objects",
               "b": "booleans", "V": "raw or structured records", "M": "dates", "m": "time deltas"}
_MAX_NPZ_MEMBERS = 8
_MAX_HEADER_BYTES = 1 << 20  # a .npy header is a few hundred bytes; a longer one is refused


def _check_dtype(dtype: np.dtype, what: str) -> None:
    if dtype.names is not None or dtype.subdtype is not None:
        raise MapError(f"{what}: holds a structured array ({len(dtype.names or ())} fields), not a grid of numbers")
    if dtype.kind not in _NUMERIC_KINDS:
        raise MapError(f"{what}: holds {_KIND_NAMES.get(dtype.kind, dtype.str)}, not real numbers")


def parse_npy(data: bytes | memoryview, what: str, limits: MapLimits, max_cells: int | None = None) -> np.ndarray:
    """A numeric array from the bytes of a ``.npy`` file (header checked before loading).

    The array is a read-only view of ``data`` (no copy: a 200 MB grid is not held twice)."""
    max_cells = limits.max_grid_cells if max_cells is None else max_cells
    f = io.BytesIO(bytes(data[:_MAX_HEADER_BYTES]))  # the header only (BytesIO would copy a view)
    try:
        major, _minor = np.lib.format.read_magic(f)
        if major == 1:
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif major in (2, 3):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise ValueError(f"unknown .npy version {major}")
    except (ValueError, EOFError, SyntaxError, TypeError) as exc:
        raise MapError(f"{what}: not a readable .npy array ({_first_line(exc)})") from None
    _check_dtype(dtype, what)
    cells = int(np.prod(shape, dtype=np.float64)) if shape else 1
    if cells > max_cells:
        raise MapError(f"{what}: {'x'.join(map(str, shape))} values is more than the {max_cells} cells allowed")
    if len(data) - f.tell() < cells * dtype.itemsize:
        raise MapError(f"{what}: not a readable .npy array (truncated: {len(data) - f.tell()} bytes of data "
                       f"for {'x'.join(map(str, shape)) or 'a scalar'} {dtype.name} values)")
    try:
        flat = np.frombuffer(data, dtype=dtype, count=cells, offset=f.tell())
        return flat.reshape(shape, order="F" if fortran else "C")
    except (ValueError, TypeError) as exc:
        raise MapError(f"{what}: not a readable .npy array ({_first_line(exc)})") from None


def _member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, data: bytes) -> bytes | memoryview:
    """The bytes of one archive member: a view of ``data`` when it is stored uncompressed
    (``np.savez``) and its CRC matches, else read (and decompressed) by ``zipfile``."""
    if info.compress_type != zipfile.ZIP_STORED or info.flag_bits & 0x1:
        return zf.read(info)
    head = data[info.header_offset:info.header_offset + 30]
    if len(head) < 30 or head[:4] != b"PK\x03\x04":
        raise zipfile.BadZipFile(f"bad local header of {info.filename!r}")
    start = info.header_offset + 30 + int.from_bytes(head[26:28], "little") + int.from_bytes(head[28:30], "little")
    body = memoryview(data)[start:start + info.compress_size]
    if len(body) != info.file_size or zlib.crc32(body) != info.CRC:
        raise zipfile.BadZipFile(f"bad CRC or size of {info.filename!r}")
    return body


def parse_npz(data: bytes, what: str, limits: MapLimits) -> tuple[np.ndarray, np.ndarray | None]:
    """Arrays ``values`` and ``bounds`` (or None) from the bytes of a ``.npz`` archive (views of
    ``data`` for members stored uncompressed, CRC checked)."""
    return read_npz(data, what, limits)[:2]


MAX_VERSION = 2**31 - 1


def read_npz(data: bytes, what: str, limits: MapLimits) -> tuple[np.ndarray, np.ndarray | None, int | None]:
    """``parse_npz``'s arrays and the map's ``version`` (the publisher's number: an optional
    scalar integer array ``version``, which ``companion map-publish`` writes; None without it),
    in one pass over the archive."""
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise MapError(f"{what}: not a readable .npz archive ({_first_line(exc)})") from None
    with zf:
        infos = zf.infolist()
        if len(infos) > _MAX_NPZ_MEMBERS:
            raise MapError(f"{what}: {len(infos)} arrays in the archive (a map has 'values' and 'bounds')")
        members = {info.filename.removesuffix(".npy"): info for info in infos}
        if "values" not in members:
            raise MapError(f"{what}: .npz map needs an array named 'values'")
        out = {}
        for name, cells in (("values", limits.max_grid_cells), ("bounds", 16), ("version", 1)):
            info = members.get(name)
            if info is None:
                out[name] = None
                continue
            if info.file_size > cells * 16 + 4096:
                raise MapError(f"{what}: array '{name}' of {info.file_size} bytes is more than allowed")
            try:
                raw = _member(zf, info, data)
            except (zipfile.BadZipFile, ValueError, OSError, EOFError, NotImplementedError, RuntimeError) as exc:
                raise MapError(f"{what}: not a readable .npz archive ({_first_line(exc)})") from None
            out[name] = _version(raw, what) if name == "version" else parse_npy(raw, f"{what}: array '{name}'", limits, cells)
    bounds = out["bounds"]
    if bounds is not None and bounds.size != 4:
        raise MapError(f"{what}: array 'bounds' must hold 4 numbers [north_min, north_max, east_min, east_max], got {bounds.size}")
    return out["values"], bounds, out["version"]


def _version(raw, what: str) -> int:
    """The ``version`` member's one integer in 0..``MAX_VERSION``."""
    try:
        arr = np.load(io.BytesIO(bytes(raw)), allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise MapError(f"{what}: array 'version' is not a readable .npy ({_first_line(exc)})") from None
    if arr.shape != () or arr.dtype.kind not in "iu" or not 0 <= int(arr) <= MAX_VERSION:
        raise MapError(f"{what}: 'version' must be one integer in 0..{MAX_VERSION}, got {arr.dtype} of shape {arr.shape}")
    return int(arr)


def parse_csv(data: bytes, what: str, limits: MapLimits) -> tuple[np.ndarray, list[float] | None]:
    """Values and the ``# bounds: ...`` of the first line (or None) from a CSV file's bytes."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise MapError(f"{what}: not a text CSV file") from None
    if "\x00" in text:
        raise MapError(f"{what}: not a text CSV file (holds NUL bytes)")
    first = text.split("\n", 1)[0]
    bounds = None
    if first.lstrip().startswith("#"):
        head = first.lstrip("# \t")
        if head.startswith("bounds:"):
            try:
                bounds = [float(v) for v in head[len("bounds:") :].replace(",", " ").split()]
            except ValueError:
                raise MapError(f"{what}: first line '# bounds: ...' must hold 4 numbers") from None
    rows = text.count("\n") + 1
    if rows > limits.max_grid_cells:
        raise MapError(f"{what}: {rows} lines is more than the {limits.max_grid_cells} cells allowed")
    try:
        values = np.loadtxt(io.StringIO(text), delimiter=",", comments="#", ndmin=2, dtype=float)
    except (ValueError, IndexError, TypeError) as exc:
        raise MapError(f"{what}: not a CSV grid of numbers ({_first_line(exc)})") from None
    return values, bounds


def _first_line(exc: BaseException, limit: int = 120) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= limit else text[: limit - 3] + "..."
