"""The MCAP log's per-tick messages encoded a chunk of rows at a time (protobuf wire format, issue 13).

The log's thread spent most of its CPU building Python message objects and formatting floats
as JSON text, one tick at a time. Here numpy writes the bytes of a whole chunk at once:

* ``pose_messages(ns, p, q)``: ``foxglove.PoseInFrame`` (frame ``ned``) for each row, the bytes
  the SDK's own encoder reads as the same message (every double written, zeros included);
* ``encode_ticks(rows)``: one ``companion.Ticks`` message for a chunk of rows, each column of
  ``TICK_COLUMNS`` a packed ``repeated double`` (field number = its place + 1; a vector column
  flattened row by row: ``position`` = x0, y0, z0, x1, ...); ``decode_ticks`` reads it back;
  ``TICKS_SCHEMA`` declares it (a ``FileDescriptorSet``, so Foxglove decodes it by name);
* ``SETPOINT`` and ``TRACKING_ERROR``: ``companion.Setpoint`` / ``companion.TrackingError``,
  messages of doubles of fixed size (``FixedMessage``: ``encode(cols)`` one message per row,
  ``decode(buf)`` a dict of its fields, ``schema_data()`` its ``FileDescriptorSet``);
* ``quaternions_from_euler(rpy)``: eq. 3.39 for (n, 3) angles, as ``quaternion_from_euler``.

Every double is written (zeros too) in a fixed place, so numpy lays out a chunk's messages in
one array; a decoder reads them as the same messages the SDK's encoder would have written.
"""

from __future__ import annotations

import numpy as np

from companion.logs.columns import TICK_COLUMNS

__all__ = ["pose_messages", "encode_ticks", "decode_ticks", "ticks_descriptor", "quaternions_from_euler",
           "TICKS_SCHEMA_NAME", "varint", "FixedMessage", "SETPOINT", "TRACKING_ERROR", "file_descriptor"]

TICKS_SCHEMA_NAME = "companion.Ticks"
_FRAME = b"\x12\x03ned"  # field 2 (frame_id), 3 bytes
# field 3 (pose, 67 bytes): position (field 1, Vector3 x y z: 27 bytes), orientation (field 2,
# Quaternion x y z w: 36 bytes), each double a one-byte key and 8 little-endian bytes
_POSE = np.dtype([("h", "u1", (5,)), ("x", "<f8"), ("ky", "u1"), ("y", "<f8"), ("kz", "u1"), ("z", "<f8"),
                  ("ho", "u1", (3,)), ("qx", "<f8"), ("kqy", "u1"), ("qy", "<f8"), ("kqz", "u1"), ("qz", "<f8"),
                  ("kqw", "u1"), ("qw", "<f8")])
assert _POSE.itemsize == 69


def varint(n: int) -> bytes:
    """Protobuf base-128 varint of ``n >= 0``."""
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def _varints(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Varints of ``0 <= v < 2**35`` as (n, 5) bytes, left-aligned, and their lengths."""
    groups = (v[:, None] >> (7 * np.arange(5))[None, :]) & 0x7F
    length = np.maximum(1, 5 - np.argmax((groups[:, ::-1] != 0), axis=1))
    length[(groups == 0).all(axis=1)] = 1
    more = np.arange(5)[None, :] < (length[:, None] - 1)
    return (groups | (more * 0x80)).astype(np.uint8), length


_HEAD = 14  # the longest timestamp field: key, length, 0x08 + 5-byte seconds, 0x10 + 5-byte nanos


def pose_messages(ns: list[int], p: np.ndarray, q_wxyz: np.ndarray) -> list[bytes]:
    """``foxglove.PoseInFrame`` bytes of each row: time ``ns[i]``, position ``p[i]`` (NED m),
    orientation ``q_wxyz[i]`` [w, x, y, z]. The timestamp field (``google.protobuf.Timestamp``:
    seconds 1, nanos 2; zeros left out as the SDK does) is right-aligned before the fixed rest."""
    n = len(ns)
    if n == 0:
        return []
    t = np.asarray(ns, dtype=np.int64)
    sec, nanos = np.divmod(t, 1_000_000_000)
    parts = []  # (bytes (n, k), how many of them each row has)
    for key, v in ((0x08, sec), (0x10, nanos)):
        vb, vl = _varints(v)
        has = v > 0
        parts.append((np.full((n, 1), key, np.uint8), has.astype(np.int64)))
        parts.append((vb, np.where(has, vl, 0)))
    body_len = sum(k for _, k in parts)
    parts = [(np.full((n, 1), 0x0A, np.uint8), np.ones(n, np.int64)),
             (body_len.astype(np.uint8)[:, None], np.ones(n, np.int64))] + parts
    total = sum(k for _, k in parts)  # the timestamp field's length, per row
    row = _HEAD + 5 + 69  # timestamp (right-aligned), frame, pose
    out = np.zeros((n, row), np.uint8)
    pos = _HEAD - total  # right-aligned: every row's message ends at the same place
    r = np.arange(n)
    for b, k in parts:
        for j in range(b.shape[1]):
            m = j < k
            out[r[m], pos[m]] = b[m, j]
            pos = pos + m
    out[:, _HEAD : _HEAD + 5] = np.frombuffer(_FRAME, np.uint8)
    a = np.empty(n, dtype=_POSE)
    a["h"] = (0x1A, 0x43, 0x0A, 0x1B, 0x09)
    a["ky"], a["kz"], a["ho"] = 0x11, 0x19, (0x12, 0x24, 0x09)
    a["kqy"], a["kqz"], a["kqw"] = 0x11, 0x19, 0x21
    a["x"], a["y"], a["z"] = p[:, 0], p[:, 1], p[:, 2]
    a["qw"], a["qx"], a["qy"], a["qz"] = q_wxyz[:, 0], q_wxyz[:, 1], q_wxyz[:, 2], q_wxyz[:, 3]
    out[:, _HEAD + 5 :] = a.view(np.uint8).reshape(n, 69)
    buf = out.tobytes()
    start = (np.arange(n) * row + _HEAD - total).tolist()
    return [buf[s : s + (row - _HEAD) + k] for s, k in zip(start, total.tolist())]


class FixedMessage:
    """A protobuf message of doubles named ``name`` (package ``companion``): ``fields`` (name,
    width) numbered from 1, width 1 a ``double``, more a packed ``repeated double`` of that
    many; every value written, so each message has the same bytes layout."""

    def __init__(self, name: str, fields: tuple[tuple[str, int], ...]) -> None:
        self.name, self.fields = name, fields
        spec = []
        for number, (field, width) in enumerate(fields, start=1):
            key = varint(number << 3 | 1) if width == 1 else varint(number << 3 | 2) + varint(8 * width)
            spec += [(f"k{number}", "u1", (len(key),)), (field, "<f8", (width,))]
            setattr(self, f"_k{number}", np.frombuffer(key, np.uint8))
        self.dtype = np.dtype(spec)

    def encode(self, cols: dict) -> list[bytes]:
        """One message per row of ``cols`` (field name -> (n,) or (n, width) values)."""
        n = len(next(iter(cols.values())))
        a = np.empty(n, dtype=self.dtype)
        for number, (field, width) in enumerate(self.fields, start=1):
            a[f"k{number}"] = getattr(self, f"_k{number}")
            a[field] = np.asarray(cols[field], dtype=np.float64).reshape(n, width)
        buf, size = a.tobytes(), self.dtype.itemsize
        return [buf[i : i + size] for i in range(0, n * size, size)]

    def decode(self, buf: bytes) -> dict:
        """The fields of one message (a float, or a list of floats for a vector) — any valid
        encoding of it (fields in any order, zeros left out)."""
        out: dict = {f: (0.0 if w == 1 else [0.0] * w) for f, w in self.fields}
        i, end = 0, len(buf)
        while i < end:
            key, i = _read_varint(buf, i)
            number, wire = key >> 3, key & 7
            if not 1 <= number <= len(self.fields) or wire not in (1, 2):
                raise ValueError(f"not a {self.name} message (field {number}, wire type {wire})")
            field, width = self.fields[number - 1]
            length = 8
            if wire == 2:
                length, i = _read_varint(buf, i)
            if i + length > end or length % 8:
                raise ValueError(f"not a {self.name} message (field {field!r} truncated)")
            v = np.frombuffer(buf, dtype="<f8", count=length // 8, offset=i).tolist()
            out[field] = v[0] if width == 1 and len(v) == 1 else v
            i += length
        return out

    def schema_data(self) -> bytes:
        return file_descriptor(self.name, [(f, w != 1) for f, w in self.fields])


SETPOINT = FixedMessage("Setpoint", (("roll", 1), ("pitch", 1), ("yaw", 1), ("thrust", 1), ("hover_thrust", 1),
                                     ("u_des", 3)))
TRACKING_ERROR = FixedMessage("TrackingError", (("position_error", 1), ("target_position", 3), ("gamma", 1),
                                                ("gamma_max", 1)))


def encode_ticks(rows: np.ndarray) -> bytes:
    """One ``companion.Ticks`` message holding ``rows`` (n, ROW_WIDTH), see the module docstring."""
    parts, a = [], 0
    for number, width in enumerate(TICK_COLUMNS.values(), start=1):
        data = np.ascontiguousarray(rows[:, a : a + width], dtype="<f8").tobytes()
        parts.append(varint(number << 3 | 2) + varint(len(data)) + data)
        a += width
    return b"".join(parts)


def decode_ticks(buf: bytes) -> dict[str, np.ndarray]:
    """The columns of one ``companion.Ticks`` message ((n,) or (n, width) floats); a message
    that is not one is a ``ValueError``."""
    names = list(TICK_COLUMNS)
    out: dict[str, list] = {}
    i, end = 0, len(buf)
    while i < end:
        key, i = _read_varint(buf, i)
        number, wire = key >> 3, key & 7
        length, i = _read_varint(buf, i)
        if wire != 2 or not 1 <= number <= len(names) or i + length > end or length % 8:
            raise ValueError(f"not a {TICKS_SCHEMA_NAME} message (field {number}, wire type {wire})")
        out.setdefault(names[number - 1], []).append(np.frombuffer(buf, dtype="<f8", count=length // 8, offset=i))
        i += length
    cols = {}
    n = None
    for name, width in TICK_COLUMNS.items():
        v = np.concatenate(out[name]) if name in out else np.zeros(0)
        k = len(v) // width
        if len(v) != k * width or (n is not None and k != n):
            raise ValueError(f"{TICKS_SCHEMA_NAME}: column {name!r} holds {len(v)} numbers, not {width} per row")
        n = k
        cols[name] = v.astype(np.float64) if width == 1 else v.reshape(k, width).astype(np.float64)
    return cols


def _read_varint(buf: bytes, i: int) -> tuple[int, int]:
    shift = result = 0
    while True:
        if i >= len(buf) or shift > 63:
            raise ValueError(f"not a {TICKS_SCHEMA_NAME} message (truncated varint)")
        b = buf[i]
        i += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, i
        shift += 7


def _len_field(number: int, data: bytes) -> bytes:
    return varint(number << 3 | 2) + varint(len(data)) + data


def file_descriptor(message: str, fields: list[tuple[str, bool]]) -> bytes:
    """``google.protobuf.FileDescriptorSet`` (proto3) of ``companion.<message>``: ``fields`` (name,
    repeated) numbered from 1, all doubles (TYPE_DOUBLE = 1; LABEL_OPTIONAL = 1, LABEL_REPEATED = 3)."""
    body = b"".join(
        _len_field(2, _len_field(1, name.encode()) + b"\x18" + varint(number) + b"\x20" + (b"\x03" if rep else b"\x01")
                   + b"\x28\x01")
        for number, (name, rep) in enumerate(fields, start=1))
    file = (_len_field(1, f"companion/{message}.proto".encode()) + _len_field(2, b"companion")
            + _len_field(4, _len_field(1, message.encode()) + body) + _len_field(12, b"proto3"))
    return _len_field(1, file)


def ticks_descriptor() -> bytes:
    """The ``FileDescriptorSet`` of ``companion.Ticks``: a ``repeated double`` per column."""
    return file_descriptor("Ticks", [(name, True) for name in TICK_COLUMNS])


def quaternions_from_euler(rpy: np.ndarray) -> np.ndarray:
    """Eq. 3.39 for each row of ``rpy`` (n, 3): unit quaternions (n, 4) [w, x, y, z] of
    ``Rz(yaw) Ry(pitch) Rx(roll)``, w >= 0 (as ``quaternion_from_euler``)."""
    h = 0.5 * np.asarray(rpy, dtype=np.float64)
    cr, cp, cy = np.cos(h).T
    sr, sp, sy = np.sin(h).T
    q = np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                  cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=1)
    n = np.sqrt((q * q).sum(axis=1))
    return q / np.where(q[:, 0] < 0.0, -n, n)[:, None]
