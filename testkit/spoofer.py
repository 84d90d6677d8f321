"""Hostile traffic on a MAVLink link, for tests and ``companion bench faults``.

``Spoofer``: someone else on the link during a signed flight. It sends, from a socket of its
own, setpoints and commands that would crash or ground the vehicle if they were obeyed
(zero thrust, a 60 degree tilt, forced disarm, AUTO.LAND, DO_SET_MODE POSCTL), in three
forms: unsigned, signed with a wrong key, and replays of genuine signed frames recorded off the
link (``record`` is a ``FaultProxy`` tap). It also sends unsigned "vehicle" frames (a pose far
away, a disarmed HEARTBEAT) to the companion. Every frame sent is counted in ``sent`` by kind,
so a test can compare it with what the receivers counted as dropped.

The fuzz frames (``FuzzFrames``, ``Fuzzer``) live in ``testkit.fuzz``; they are still importable
from here. ``PROTECTED_IDS`` is ``mavwire.messages.PROTECTED``: the setpoints and commands.
"""

from __future__ import annotations

import collections
import math
import socket
import threading
from typing import Callable

from pymavlink.dialects.v20 import common as M

from companion.mavlink_io.signing import signing_timestamp_now
from mavwire.messages import COMMANDS, PROTECTED as PROTECTED_IDS

__all__ = ["Spoofer", "SpoofThread", "FuzzFrames", "Fuzzer", "PROTECTED_IDS"]

NAN = float("nan")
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
            kind = "replayed_command" if _msg_id(frame) in COMMANDS else "replayed_setpoint"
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


def __getattr__(name: str):
    # ``from testkit.spoofer import FuzzFrames, Fuzzer`` as before the split; imported lazily
    # because testkit.fuzz builds its frames with the helpers above
    if name in ("FuzzFrames", "Fuzzer"):
        from testkit import fuzz
        return getattr(fuzz, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
