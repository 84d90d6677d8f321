"""Reading Foxglove's protobuf messages without a protobuf library (tests, figures).

``fields(buf)`` splits protobuf wire format into ``{field number: [values]}`` (varint -> int,
length-delimited -> bytes, fixed64/32 -> bytes); ``double``/``floats`` decode the fixed ones.
``grid(buf)`` and ``scene_lines(buf)`` read the two Foxglove messages our figures need; field
numbers are those of the schemas ``foxglove-sdk`` writes (``foxglove/Grid.proto``,
``SceneUpdate.proto``, ``LinePrimitive.proto``, ``Pose.proto``, ``Vector2/3.proto``).
"""

from __future__ import annotations

import struct

import numpy as np

__all__ = ["fields", "double", "uint", "grid", "scene_lines", "scene_cylinders", "pose"]


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = result = 0
    while True:
        b = buf[i]
        i += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, i
        shift += 7


def fields(buf: bytes) -> dict[int, list]:
    out: dict[int, list] = {}
    i, n = 0, len(buf)
    while i < n:
        key, i = _varint(buf, i)
        num, wt = key >> 3, key & 7
        if wt == 0:
            v, i = _varint(buf, i)
        elif wt == 1:
            v, i = buf[i:i + 8], i + 8
        elif wt == 2:
            ln, i = _varint(buf, i)
            v, i = buf[i:i + ln], i + ln
        elif wt == 5:
            v, i = buf[i:i + 4], i + 4
        else:
            raise ValueError(f"protobuf wire type {wt} not supported")
        out.setdefault(num, []).append(v)
    return out


def double(f: dict, num: int, default: float = 0.0) -> float:
    return struct.unpack("<d", f[num][0])[0] if num in f else default


def uint(f: dict, num: int, default: int = 0) -> int:
    """A uint32 field (varint, or fixed32 as foxglove's schemas declare some)."""
    if num not in f:
        return default
    v = f[num][0]
    return struct.unpack("<I", v)[0] if isinstance(v, bytes) else int(v)


def _vec(buf: bytes | None, n: int) -> tuple:
    f = fields(buf) if buf else {}
    return tuple(double(f, k + 1) for k in range(n))


def pose(buf: bytes | None) -> tuple[tuple, tuple]:
    """(position (x, y, z), orientation (w, x, y, z)) of a ``foxglove.Pose``."""
    f = fields(buf) if buf else {}
    p = _vec(f.get(1, [None])[0], 3)
    qf = fields(f[2][0]) if 2 in f else {}
    return p, (double(qf, 4, 0.0), double(qf, 1), double(qf, 2), double(qf, 3))


def grid(buf: bytes) -> dict:
    """A ``foxglove.Grid`` of one float32 field: ``values`` [row (y), column (x)], ``origin``
    (x, y) of its pose, ``cell`` (x, y) size."""
    f = fields(buf)
    cols = uint(f, 4)
    origin, _q = pose(f.get(3, [None])[0])
    cell = _vec(f[5][0], 2)
    stride = uint(f, 6)
    data = np.frombuffer(f[9][0], dtype="<f4")
    rows = len(f[9][0]) // stride
    return {"values": data.reshape(rows, stride // 4)[:, :cols], "origin": origin[:2], "cell": cell,
            "frame_id": f[2][0].decode() if 2 in f else ""}


def _entities(buf: bytes) -> list[dict]:
    return [fields(e) for e in fields(buf).get(2, [])]


def scene_lines(buf: bytes) -> list[tuple[str, np.ndarray]]:
    """(entity id, points (N, 3)) of every line of a ``foxglove.SceneUpdate``."""
    out = []
    for e in _entities(buf):
        eid = e[3][0].decode() if 3 in e else ""
        for line in e.get(11, []):
            pts = [_vec(p, 3) for p in fields(line).get(5, [])]
            out.append((eid, np.array(pts, dtype=float).reshape(-1, 3)))
    return out


def scene_cylinders(buf: bytes) -> list[tuple[tuple, tuple]]:
    """(position, size (x, y, z)) of every cylinder of a ``foxglove.SceneUpdate``."""
    out = []
    for e in _entities(buf):
        for c in e.get(10, []):
            cf = fields(c)
            p, _q = pose(cf.get(1, [None])[0])
            out.append((p, _vec(cf.get(2, [None])[0], 3)))
    return out
