"""Hostile traffic on a MAVLink link, for tests and ``companion bench faults``.

``Spoofer``: someone else on the link during a signed flight. It sends, from a socket of its
own, setpoints and commands that would crash or ground the vehicle if they were obeyed
(zero thrust, a 60 degree tilt, forced disarm, AUTO.LAND, DO_SET_MODE POSCTL), in three
forms: unsigned, signed with a wrong key, and replays of genuine signed frames recorded off the
link (``record`` is a ``FaultProxy`` tap). It also sends unsigned "vehicle" frames (a pose far
away, a disarmed HEARTBEAT) to the companion. Every frame sent is counted in ``sent`` by kind,
so a test can compare it with what the receivers counted as dropped.

``FuzzFrames``: seeded random and mutated MAVLink frames for one direction of the link
(``"up"``: to the autopilot, ``"down"``: to the companion): random bytes, bit flips,
truncation, length-byte changes, CRC damage, bad incompat flags, MAVLink 1 frames, several
frames in one datagram, and frames re-packed with a *valid* CRC that the receiver must still
refuse: foreign system ids, foreign targets, NaN / inf fields, timestamps far in the past,
oversized payloads. A datagram that would parse into a frame the receiver must obey (a
well-formed command or setpoint to it, a sane pose from its autopilot: possible when a
mutation happens to keep a valid CRC) is replaced, so the fuzz tests robustness, not
authentication (the signing test does that). ``Fuzzer`` sends a fixed number of them through a
``FaultProxy`` at a bounded rate in a thread.
"""

from __future__ import annotations

import collections
import math
import random
import socket
import struct
import threading
import time
from typing import Callable

from pymavlink.dialects.v20 import common as M
from pymavlink.generator.mavcrc import x25crc

from companion.mavlink_io.codec import MavlinkCodec
from companion.mavlink_io.signing import signing_timestamp_now

__all__ = ["Spoofer", "SpoofThread", "FuzzFrames", "Fuzzer", "PROTECTED_IDS"]

PROTECTED_IDS = {M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET, M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED,
                 M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT, M.MAVLINK_MSG_ID_COMMAND_LONG,
                 M.MAVLINK_MSG_ID_COMMAND_INT}
NAN, INF = float("nan"), float("inf")
_FORCE_DISARM = 21196.0


def _mav(system: int, component: int, key: bytes | None = None) -> M.MAVLink:
    mav = M.MAVLink(None, system, component)
    mav.robust_parsing = True
    if key is not None:
        mav.signing.secret_key = bytes(key)
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 0
        mav.signing.timestamp = signing_timestamp_now()
    return mav


def _pack(mav: M.MAVLink, msg) -> bytes:
    frame = bytes(msg.pack(mav))
    mav.seq = (mav.seq + 1) & 0xFF
    return frame


def _msg_id(frame: bytes) -> int | None:
    if len(frame) >= 10 and frame[0] == 0xFD:
        return frame[7] | (frame[8] << 8) | (frame[9] << 16)
    return None


# ---------------------------------------------------------------------------- spoofer
class Spoofer:
    """Unsigned, wrongly signed and replayed setpoints/commands (see the module docstring).

    ``vehicle``: (host, port) of the autopilot; ``companion()``: returns the companion's
    address or None (e.g. ``lambda: proxy.client``); ``wrong_key``: 32 bytes that are not the
    link's key. The companion's own system/component ids are used, as an impostor would.
    """

    def __init__(self, vehicle: tuple[str, int], companion: Callable[[], tuple | None] | None = None,
                 *, wrong_key: bytes = bytes(range(100, 132)), target_system: int = 1,
                 target_component: int = 1, as_system: int = 1, as_component: int = 191,
                 max_recorded: int = 256):
        self.vehicle = vehicle
        self.companion = companion or (lambda: None)
        self.target = (target_system, target_component)
        self._plain = _mav(as_system, as_component)
        self._wrong = _mav(as_system, as_component, wrong_key)
        self._vehicle_plain = _mav(target_system, target_component)
        self._recorded: collections.deque[bytes] = collections.deque(maxlen=max_recorded)
        self._replayed = 0
        self.sent: collections.Counter[str] = collections.Counter()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._lock = threading.Lock()
        #: clear it to stop the frames to the companion (e.g. before it closes its link, so
        #: that every frame sent to it was seen by it)
        self.companion_enabled = threading.Event()
        self.companion_enabled.set()

    def close(self) -> None:
        self._sock.close()

    # -- recording genuine frames (FaultProxy tap) --------------------------------------------
    def record(self, direction: str, data: bytes) -> None:
        """Keep genuine signed setpoints and commands going to the vehicle, to replay them."""
        if direction != "up" or len(data) < 22 or data[0] != 0xFD or not data[2] & 0x01:
            return
        if _msg_id(data) in PROTECTED_IDS:
            with self._lock:
                self._recorded.append(bytes(data))

    @property
    def recorded(self) -> int:
        return len(self._recorded)

    # -- what it sends -------------------------------------------------------------------------
    def _hostile_messages(self) -> list[tuple[str, object]]:
        ts, tc = self.target
        tilt = math.radians(60.0)
        q_tilt = (math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0)
        return [
            ("setpoint", M.MAVLink_set_attitude_target_message(0, ts, tc, 7, (1.0, 0, 0, 0), 0, 0, 0, 0.0)),
            ("setpoint", M.MAVLink_set_attitude_target_message(0, ts, tc, 7, q_tilt, 0, 0, 0, 1.0)),
            ("setpoint", M.MAVLink_set_position_target_local_ned_message(
                0, ts, tc, M.MAV_FRAME_LOCAL_NED, 0b110111111000, 50.0, 50.0, -30.0, 0, 0, 0, 0, 0, 0, 0, 0)),
            ("command", M.MAVLink_command_long_message(ts, tc, 400, 0, 0.0, _FORCE_DISARM, 0, 0, 0, 0, 0)),
            ("command", M.MAVLink_command_long_message(ts, tc, 21, 0, 0, 0, 0, NAN, NAN, NAN, NAN)),
            ("command", M.MAVLink_command_long_message(ts, tc, 176, 0, 1.0, 3.0, 0.0, 0, 0, 0, 0)),
            ("command", M.MAVLink_command_int_message(ts, tc, 0, 400, 0, 0, 0.0, _FORCE_DISARM, 0, 0, 0, 0, 0)),
        ]

    def _to_vehicle(self, kind: str, frame: bytes) -> None:
        try:
            self._sock.sendto(frame, self.vehicle)
        except OSError:
            self.sent["send_failed"] += 1
            return
        self.sent[kind] += 1

    def send_round(self) -> int:
        """One round: every hostile message unsigned and wrongly signed, replays, and unsigned
        vehicle frames to the companion. Returns the frames sent."""
        before = sum(self.sent.values())
        for what, msg in self._hostile_messages():
            self._to_vehicle(f"unsigned_{what}", _pack(self._plain, msg))
            self._to_vehicle(f"bad_signature_{what}", _pack(self._wrong, msg))
        with self._lock:
            # replay frames recorded a while ago (never the newest: the genuine one may still
            # be on its way), setpoints and commands alike
            old = list(self._recorded)[: max(0, len(self._recorded) - 16)]
        for frame in old[-4:] + old[:2]:
            kind = "replayed_command" if _msg_id(frame) in (M.MAVLINK_MSG_ID_COMMAND_LONG,
                                                            M.MAVLINK_MSG_ID_COMMAND_INT) else "replayed_setpoint"
            self._to_vehicle(kind, frame)
        comp = self.companion() if self.companion_enabled.is_set() else None
        if comp is not None:
            hb = M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0, 0, M.MAV_STATE_CRITICAL, 3)
            lpn = M.MAVLink_local_position_ned_message(4_000_000_000, 40.0, -40.0, -30.0, 5.0, 5.0, 0.0)
            for msg in (hb, lpn):
                try:
                    self._sock.sendto(_pack(self._vehicle_plain, msg), comp)
                    self.sent["unsigned_to_companion"] += 1
                except OSError:
                    self.sent["send_failed"] += 1
        return sum(self.sent.values()) - before

    def to_vehicle_total(self) -> int:
        """Frames sent to the vehicle (all of them must be refused there)."""
        return sum(v for k, v in self.sent.items() if k not in ("unsigned_to_companion", "send_failed"))

    def by_form(self) -> dict[str, int]:
        """Frames sent to the vehicle by form: unsigned, bad_signature, replayed."""
        out = collections.Counter()
        for k, v in self.sent.items():
            for form in ("unsigned", "bad_signature", "replayed"):
                if k.startswith(form + "_") and k != "unsigned_to_companion":
                    out[form] += v
        return dict(out)


class SpoofThread:
    """Run ``spoofer.send_round()`` every ``period_s`` in a thread until stopped or
    ``max_rounds`` rounds were sent."""

    def __init__(self, spoofer: Spoofer, period_s: float = 0.01, max_rounds: int = 2000):
        self.spoofer = spoofer
        self.period_s = period_s
        self.max_rounds = max_rounds
        self.rounds = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="spoofer", daemon=True)

    def start(self) -> "SpoofThread":
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.is_set() and self.rounds < self.max_rounds:
            self.spoofer.send_round()
            self.rounds += 1
            self._stop.wait(self.period_s)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


# ---------------------------------------------------------------------------- fuzzing
_UP_OBEYED = PROTECTED_IDS | {M.MAVLINK_MSG_ID_PARAM_SET, M.MAVLINK_MSG_ID_MISSION_ITEM_INT,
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
