"""The fleet's message and its versioned compact encoding (issue 18), validated at the edge.

One message kind, sent by every member ``publish_rate_hz`` times a second (little-endian
``struct``, no pickling, no JSON):

    header  "FLT" version:u8 vehicle:u16 seq:u32 map_version:u32 time:f64 position:3 f32
            flags:u8 first_segment:u32 n_segments:u16 n_plan:u8 n_claims:u8 n_acks:u8
    segments  n_segments x (p_north, p_east, q_north, q_east) f32: the sender's own flown
              footprint segments first_segment .. first_segment + n - 1 (its running numbers)
    plan      n_plan x (north, east) f32: the next waypoints of its plan
    claims    n_claims x (task:u16, bid:f32): its bundle, in order (``allocation``)
    acks      n_acks x (vehicle:u16, count:u32): how many of that vehicle's segments it holds
              contiguously from 0 (the others resend what is missing: loss, a late joiner)

``decode`` refuses anything malformed with ``FleetMessageError`` naming what is wrong: a wrong
magic or version, lengths that do not add up, NaN or infinite numbers, coordinates beyond
``COORD_LIMIT_M``, counts beyond the limits, duplicate tasks.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import numpy as np

__all__ = ["FleetMessage", "FleetMessageError", "encode", "decode", "VERSION", "COORD_LIMIT_M",
           "MAX_SEGMENTS", "MAX_PLAN", "MAX_CLAIMS", "MAX_ACKS", "FLAG_DONE", "FLAG_LEAVING",
           "FLAG_GROUNDED", "FLAG_CLAIM"]

MAGIC = b"FLT"
VERSION = 1
COORD_LIMIT_M = 1.0e6
MAX_SEGMENTS, MAX_PLAN, MAX_CLAIMS, MAX_ACKS = 1024, 16, 32, 255
FLAG_DONE = 1  # the sender's planner has nothing left to do
FLAG_LEAVING = 2  # the sender is leaving the fleet (landing)
FLAG_GROUNDED = 4  # on the ground (before its take-off, or landed): not a flyer the envelope counts
FLAG_CLAIM = 8  # about to take off: it claims its column (``airspace``)
_HEADER = struct.Struct("<3sBHIIdfffBIHBBB")
_SEG = struct.Struct("<ffff")
_PT = struct.Struct("<ff")
_CLAIM = struct.Struct("<Hf")
_ACK = struct.Struct("<HI")


class FleetMessageError(ValueError):
    """A fleet message refused at the edge."""


@dataclass(frozen=True)
class FleetMessage:
    """What one member tells the others (module docstring); positions local NED metres."""

    vehicle_id: int
    seq: int
    map_version: int
    time_s: float  # the sender's vehicle time
    position_ned: tuple[float, float, float]
    first_segment: int = 0
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2)))  # (n, 2, 2): p, q
    plan: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (n, 2)
    claims: tuple[tuple[int, float], ...] = ()
    acks: tuple[tuple[int, int], ...] = ()
    flags: int = 0


def _finite(values, what: str) -> None:
    a = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(a)):
        raise FleetMessageError(f"fleet message: {what} is not finite")
    if a.size and float(np.max(np.abs(a))) > COORD_LIMIT_M:
        raise FleetMessageError(f"fleet message: {what} beyond {COORD_LIMIT_M:g} m")


def _check(m: FleetMessage) -> None:
    if not 1 <= m.vehicle_id <= 65535:
        raise FleetMessageError(f"fleet message: vehicle id {m.vehicle_id} outside 1..65535")
    if not math.isfinite(m.time_s):
        raise FleetMessageError("fleet message: time is not finite")
    _finite(m.position_ned, "position")
    _finite(m.segments, "a segment")
    _finite(m.plan, "the plan")
    if len(m.segments) > MAX_SEGMENTS or len(m.plan) > MAX_PLAN or len(m.claims) > MAX_CLAIMS \
            or len(m.acks) > MAX_ACKS:
        raise FleetMessageError("fleet message: too many segments, plan points, claims or acks")
    tasks = [t for t, _ in m.claims]
    if len(set(tasks)) != len(tasks):
        raise FleetMessageError("fleet message: a task claimed twice in one bundle")
    if not all(math.isfinite(b) and b >= 0 for _, b in m.claims):
        raise FleetMessageError("fleet message: a bid is negative or not finite")
    if any(not 1 <= v <= 65535 or c < 0 for v, c in m.acks):
        raise FleetMessageError("fleet message: an ack names a bad vehicle id or count")


def encode(m: FleetMessage) -> bytes:
    """The wire bytes of ``m`` (checked first: nothing NaN reaches the wire)."""
    _check(m)
    seg = np.asarray(m.segments, dtype="<f4").reshape(-1, 4)
    plan = np.asarray(m.plan, dtype="<f4").reshape(-1, 2)
    head = _HEADER.pack(MAGIC, VERSION, m.vehicle_id, m.seq & 0xFFFFFFFF, m.map_version & 0xFFFFFFFF,
                        float(m.time_s), *(float(x) for x in m.position_ned), m.flags & 0xFF,
                        m.first_segment, len(seg), len(plan), len(m.claims), len(m.acks))
    claims = b"".join(_CLAIM.pack(int(t), float(b)) for t, b in m.claims)
    acks = b"".join(_ACK.pack(int(v), int(c)) for v, c in m.acks)
    return head + seg.tobytes() + plan.tobytes() + claims + acks


def decode(data: bytes) -> FleetMessage:
    """The message in ``data``; ``FleetMessageError`` if it is not a valid one."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise FleetMessageError(f"fleet message: expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) < _HEADER.size:
        raise FleetMessageError(f"fleet message: {len(data)} bytes, shorter than the header")
    (magic, version, vid, seq, mver, t, pn, pe, pd, flags, first, n_seg, n_plan, n_claims,
     n_acks) = _HEADER.unpack_from(data, 0)
    if magic != MAGIC:
        raise FleetMessageError("fleet message: bad magic")
    if version != VERSION:
        raise FleetMessageError(f"fleet message: version {version}, expected {VERSION}")
    size = _HEADER.size + n_seg * _SEG.size + n_plan * _PT.size + n_claims * _CLAIM.size + n_acks * _ACK.size
    if len(data) != size:
        raise FleetMessageError(f"fleet message: {len(data)} bytes, the header says {size}")
    o = _HEADER.size
    seg = np.frombuffer(data, dtype="<f4", count=4 * n_seg, offset=o).astype(float).reshape(-1, 2, 2)
    o += n_seg * _SEG.size
    plan = np.frombuffer(data, dtype="<f4", count=2 * n_plan, offset=o).astype(float).reshape(-1, 2)
    o += n_plan * _PT.size
    claims = tuple((t_, float(b)) for t_, b in (_CLAIM.unpack_from(data, o + k * _CLAIM.size) for k in range(n_claims)))
    o += n_claims * _CLAIM.size
    acks = tuple(_ACK.unpack_from(data, o + k * _ACK.size) for k in range(n_acks))
    m = FleetMessage(vid, seq, mver, t, (pn, pe, pd), first, seg, plan, claims, acks, flags)
    _check(m)
    return m
