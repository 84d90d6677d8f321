"""Fuzz frames on a MAVLink link, for tests and ``companion bench faults``.

``FuzzFrames``: seeded random and mutated MAVLink frames for one direction of the link
(``"up"``: to the autopilot, ``"down"``: to the companion): random bytes, bit flips,
truncation, length-byte changes, CRC damage, bad incompat flags, MAVLink 1 frames, several
frames in one datagram, and frames re-packed with a *valid* CRC that the receiver must still
refuse: foreign system ids, foreign targets, NaN / inf fields, timestamps far in the past,
oversized payloads. A datagram that would parse into a frame the receiver must obey (a
well-formed command or setpoint to it, a sane pose from its autopilot: possible when a
mutation happens to keep a valid CRC) is replaced, so the fuzz tests robustness, not
authentication (the signing test, with ``testkit.spoofer.Spoofer``, does that). ``Fuzzer``
sends a fixed number of them through a ``FaultProxy`` at a bounded rate in a thread.
"""

from __future__ import annotations

import collections
import math
import random
import struct
import threading
import time
from typing import Callable

from pymavlink.dialects.v20 import common as M
from pymavlink.generator.mavcrc import x25crc

from companion.mavlink_io.codec import MavlinkCodec
from mavwire.messages import PROTECTED
from testkit.spoofer import _mav, _msg_id, _pack

__all__ = ["FuzzFrames", "Fuzzer"]

NAN, INF = float("nan"), float("inf")

_UP_OBEYED = PROTECTED | {M.MAVLINK_MSG_ID_PARAM_SET, M.MAVLINK_MSG_ID_MISSION_ITEM_INT,
                          M.MAVLINK_MSG_ID_MISSION_COUNT, M.MAVLINK_MSG_ID_SET_MODE,
                          M.MAVLINK_MSG_ID_MANUAL_CONTROL, M.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE}


class FuzzFrames:
    """Seeded hostile datagrams for one direction (see the module docstring).

    ``next()`` returns ``(category, datagram)``; ``counts`` counts categories. ``autopilot`` is
    the autopilot's (system, component); the companion is (system, 191).
    """

    CATEGORIES = ("random_bytes", "bit_flips", "truncated", "length_byte", "crc_damage",
                  "bad_flags", "mavlink1", "foreign_system", "foreign_target", "nan_fields",
                  "stale_timestamp", "oversized")
    #: categories whose header and declared length stay intact (not last in a datagram)
    DELIMITED = ("payload_bit_flips", "crc_damage", "foreign_system", "foreign_target", "nan_fields",
                 "stale_timestamp", "oversized")

    def __init__(self, direction: str, seed: int = 0, autopilot: tuple[int, int] = (1, 1)):
        if direction not in ("up", "down"):
            raise ValueError("direction must be 'up' or 'down'")
        self.direction = direction
        self.rng = random.Random(f"fuzz-{seed}-{direction}")
        self.autopilot = autopilot
        self.counts: collections.Counter[str] = collections.Counter()
        self.replaced = 0
        # the receiver's own parser classifies what we generate: the stub's edge for "up"
        # (it accepts longer payloads than it knows, as MAVLink 2 extensions allow), the
        # companion's codec for "down"
        if direction == "up":
            from sitl_stub.inbound import Inbound
            self._check_up = Inbound(autopilot[0], autopilot[1])
        self._check = MavlinkCodec(255, 0)
        sysid, compid = autopilot
        self._src = _mav(sysid, compid) if direction == "down" else _mav(sysid, 191)
        self._v1 = M.MAVLink(None, sysid, compid if direction == "down" else 191)
        self._v1.WIRE_PROTOCOL_VERSION = "1.0"
        rng = self.rng
        if direction == "up":  # the stub obeys commands from any system, and old setpoints
            skip = ("foreign_system", "stale_timestamp", "oversized")
        else:
            skip = ()
        self._categories = (tuple(c for c in self.DELIMITED if c not in skip),
                            tuple(c for c in self.CATEGORIES if c not in skip[1:]))
        self._pool = [_pack(self._src, m) for m in self._genuine(time_ms=60_000)]
        self._pools = {"mavlink1": [], "foreign_system": [], "foreign_target": [],
                       "nan_fields": [], "stale_timestamp": []}
        nan_ids = (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
                   M.MAVLINK_MSG_ID_ODOMETRY, M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET)
        for _ in range(64):
            for m in self._genuine(60_000):
                try:
                    self._pools["mavlink1"].append(_pack(self._v1, m))
                except Exception:  # noqa: BLE001 - a v2-only message id
                    pass
            mav = _mav(rng.randrange(2, 256), rng.randrange(256))
            self._pools["foreign_system"] += [_pack(mav, m) for m in self._genuine(rng.randrange(1 << 32))]
            self._pools["foreign_target"] += [
                _pack(self._src, m) for m in self._genuine(60_000, sysid=rng.randrange(2, 256))
                if hasattr(m, "target_system")]
            value = rng.choice((NAN, INF, -INF, 1e38))
            self._pools["nan_fields"] += [_pack(self._src, m) for m in self._genuine(60_000, nan=value)
                                          if m.get_msgId() in nan_ids]
            # stale ATTITUDE_QUATERNION (and SET_ATTITUDE_TARGET up): refused as out of order.
            # Not LOCAL_POSITION_NED: after 50 backward stamps in a row the pose assembler
            # takes a new time base (an autopilot reboot, by design), so a burst of them is a
            # forged pose on an unsigned link, not fuzz
            self._pools["stale_timestamp"] += [_pack(self._src, m)
                                               for m in self._genuine(rng.randrange(0, 1000))[1:2]]

    # -- genuine-looking frames ------------------------------------------------------------------
    def _genuine(self, time_ms: int, sysid: int | None = None, nan: float | None = None) -> list:
        """Messages such as this direction carries (``nan`` replaces the float fields)."""
        ts, tc = self.autopilot
        if sysid is not None:
            ts = sysid
        f = (lambda v: v) if nan is None else (lambda v: nan)
        if self.direction == "down":
            return [
                M.MAVLink_local_position_ned_message(time_ms, f(0.5), f(-1.0), f(-1.0), f(0.1), f(0.0), f(0.0)),
                M.MAVLink_attitude_quaternion_message(time_ms, f(1.0), f(0.0), f(0.0), f(0.0), f(0), f(0), f(0)),
                M.MAVLink_heartbeat_message(2, 12, 157, 6 << 16, 4, 3),
                M.MAVLink_extended_sys_state_message(0, 2),
                M.MAVLink_command_ack_message(176, 0, 0, 0, 1, 191),
                M.MAVLink_statustext_message(6, b"fuzz"),
                M.MAVLink_odometry_message(time_ms * 1000, 1, 12, f(0.5), f(-1.0), f(-1.0),
                                           [f(1.0), f(0.0), f(0.0), f(0.0)], f(0.1), f(0), f(0),
                                           f(0), f(0), f(0), [NAN] * 21, [NAN] * 21, 0, 0, 100),
                M.MAVLink_sys_status_message(0, 0, 0, 500, 12000, -1, -1, 0, 0, 0, 0, 0, 0),
            ]
        return [
            M.MAVLink_set_attitude_target_message(time_ms, ts, tc, 7, [f(1.0), f(0.0), f(0.0), f(0.0)], 0, 0, 0, f(0.5)),
            M.MAVLink_set_position_target_local_ned_message(time_ms, ts, tc, 1, 0b110111111000, f(1.0), f(1.0), f(-1.0),
                                                            0, 0, 0, 0, 0, 0, 0, 0),
            M.MAVLink_command_long_message(ts, tc, 511, 0, 32, 20000.0, 0, 0, 0, 0, 0),
            M.MAVLink_command_long_message(ts, tc, 400, 0, 0.0, 21196.0, 0, 0, 0, 0, 0),
            M.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3),
            M.MAVLink_timesync_message(0, 12345),
            M.MAVLink_param_request_read_message(ts, tc, b"COM_OF_LOSS_T", -1),
        ]

    # -- the classifier --------------------------------------------------------------------------
    def _obeyed(self, datagram: bytes) -> bool:
        """Would the receiver act on something in ``datagram``? (then it is not fuzz)."""
        if self.direction == "up":
            for msg in self._check_up.frames(datagram):
                mid = msg.get_msgId()
                if mid in _UP_OBEYED:
                    if mid == M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET and not all(
                            math.isfinite(v) for v in (*msg.q, msg.thrust)):
                        continue  # a NaN setpoint: refused by the vehicle
                    return True
            return False
        for msg, _frame in self._check.feed(datagram):
            mid = msg.get_msgId()
            if True:
                if (msg.get_srcSystem(), msg.get_srcComponent()) != self.autopilot:
                    continue  # another system: ignored by the companion
                if mid == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                    if all(math.isfinite(v) for v in (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz)) \
                            and msg.time_boot_ms >= 10_000:
                        return True
                elif mid == M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
                    q = (msg.q1, msg.q2, msg.q3, msg.q4)
                    if all(math.isfinite(v) for v in q) and msg.time_boot_ms >= 10_000 \
                            and 0.9 < math.sqrt(sum(v * v for v in q)) < 1.1:
                        return True
                elif mid == M.MAVLINK_MSG_ID_ODOMETRY:
                    if all(math.isfinite(v) for v in (msg.x, msg.y, msg.z, msg.vx, *msg.q)) \
                            and msg.time_usec >= 10_000_000:
                        return True
                elif mid in (M.MAVLINK_MSG_ID_HEARTBEAT, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
                             M.MAVLINK_MSG_ID_COMMAND_ACK, M.MAVLINK_MSG_ID_HOME_POSITION,
                             M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, M.MAVLINK_MSG_ID_PARAM_VALUE):
                    return True
        return False

    # -- generation ------------------------------------------------------------------------------
    def _one(self, cat: str) -> bytes:
        rng = self.rng
        base = bytearray(rng.choice(self._pool))
        if cat == "random_bytes":
            n = rng.randrange(0, 300)
            data = bytearray(rng.randbytes(n))
            if n and rng.random() < 0.5:
                data[0] = rng.choice((0xFD, 0xFE))
            return bytes(data)
        if cat == "bit_flips":
            for _ in range(rng.randint(1, 3)):
                i = rng.randrange(len(base))
                base[i] ^= 1 << rng.randrange(8)
            return bytes(base)
        if cat == "payload_bit_flips":
            for _ in range(rng.randint(1, 3)):
                i = rng.randrange(10, len(base))
                base[i] ^= 1 << rng.randrange(8)
            return bytes(base)
        if cat == "truncated":
            return bytes(base[: rng.randrange(0, len(base))])
        if cat == "length_byte":
            base[1] = rng.randrange(256)
            return bytes(base)
        if cat == "crc_damage":
            i = len(base) - 1 - rng.randrange(2)
            base[i] = (base[i] + rng.randrange(1, 256)) & 0xFF
            return bytes(base)
        if cat == "bad_flags":
            base[2] = rng.randrange(2, 256)
            return bytes(base)
        if cat in self._pools:
            frame = rng.choice(self._pools[cat])
            if cat == "mavlink1":
                frame = bytearray(frame)
                frame[rng.randrange(1, len(frame))] ^= 0x10
                frame = bytes(frame)
            return frame
        if cat == "oversized":
            frame = bytearray(base)
            plen = frame[1]
            extra = rng.randbytes(rng.randint(1, 40))
            body = frame[1:10 + plen]
            body[0] = min(255, plen + len(extra))
            payload = bytes(body) + extra[: body[0] - plen]
            crc_extra = M.mavlink_map[_msg_id(bytes(frame))].crc_extra
            crc = x25crc(payload)
            crc.accumulate(bytes([crc_extra]))
            return bytes([0xFD]) + payload + struct.pack("<H", crc.crc)
        raise ValueError(cat)

    def next(self, max_frames: int = 1) -> tuple[int, bytes]:
        """One datagram of 1..``max_frames`` hostile frames the receiver must all refuse;
        returns ``(frames, datagram)``. Frames that keep their header and length intact come
        first; the last may be anything (a truncated or length-damaged frame, random bytes), so
        the receiver's parser meets every frame of the datagram."""
        rng = self.rng
        delimited, last = self._categories
        for _ in range(100):
            n = rng.randint(1, max_frames)
            cats = [rng.choice(delimited) for _ in range(n - 1)] + [rng.choice(last)]
            data = b"".join(self._one(c) for c in cats)
            if not self._obeyed(data):
                for c in cats:
                    self.counts[c] += 1
                return n, data
            self.replaced += 1
        raise RuntimeError("could not generate a refusable datagram")  # pragma: no cover


class Fuzzer:
    """Send exactly ``count`` fuzz frames per direction through ``inject(direction, data)``,
    in datagrams of 1..``max_frames`` frames, at most ``rate_hz`` datagrams per second per
    direction, in a thread. ``sent`` counts frames, ``datagrams`` datagrams."""

    def __init__(self, inject: Callable[[str, bytes], bool], count: int = 100_000,
                 rate_hz: float = 5_000.0, seed: int = 0, directions=("up", "down"),
                 can_send: Callable[[str], bool] | None = None, max_frames: int = 6):
        if not 0 < count <= 10_000_000 or not 0 < rate_hz <= 1e6:
            raise ValueError("count must be in 1..1e7 and rate_hz in (0, 1e6]")
        self.inject = inject
        self.count = count
        self.rate_hz = rate_hz
        self.directions = tuple(directions)
        self.can_send = can_send or (lambda _d: True)
        self.max_frames = max_frames
        self.frames = {d: FuzzFrames(d, seed) for d in self.directions}
        self.sent = collections.Counter()
        self.datagrams = collections.Counter()
        # generated up front, so that sending is cheap and the flight is not slowed by it
        self._queued: dict[str, list[tuple[int, bytes]]] = {}
        for d in self.directions:
            out, total = [], 0
            while total < count:
                n, data = self.frames[d].next(min(max_frames, count - total))
                out.append((n, data))
                total += n
            out.reverse()
            self._queued[d] = out
        self.failed = collections.Counter()
        self.started_at: float | None = None
        self.finished_at: float | None = None
        self.done = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fuzzer", daemon=True)

    def start(self) -> "Fuzzer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(10.0)

    def _run(self) -> None:
        self.started_at = time.time()
        batch = 10
        period = batch / self.rate_hz
        next_t = time.monotonic()
        try:
            while not self._stop.is_set() and any(self._queued[d] for d in self.directions):
                for d in self.directions:
                    if not self.can_send(d):
                        continue
                    queue = self._queued[d]
                    for _ in range(batch):
                        if not queue:
                            break
                        n, data = queue.pop()
                        if self.inject(d, data):
                            self.sent[d] += n
                            self.datagrams[d] += 1
                        else:
                            self.failed[d] += n
                next_t += period
                delay = next_t - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    next_t = time.monotonic()
        finally:
            self.finished_at = time.time()
            self.done.set()
