"""MAVLink 2 signing (SPEC §9): one verifier, one refusal enum, stamps that follow the clock.

A signed MAVLink 2 frame ends with a 13-byte block: link id (1 byte), timestamp (6 bytes,
little-endian, 10 µs units since 2015-01-01 00:00 UTC) and the first 6 bytes of
``sha256(secret_key + frame_without_those_6_bytes)``.

Incoming (``SignatureVerifier.check``): the signature is checked first and a stream's timestamp
recorded only after it verified (pymavlink records it before, so one forged frame with a future
stamp could block the genuine stream). Then, per stream ``(link id, system id, component id)``:

- a known stream (seen since start, or restored from the state file) must stamp strictly newer
  than its newest accepted frame, else ``Refusal.REPLAYED`` — whatever the window;
- a fresh stream is accepted if its first stamp is at most ``fresh_stream_window_s`` (default
  60 s, the MAVLink rule) behind the newer of our clock and the newest stamp seen, else
  ``Refusal.STALE_STREAM``. Stamps ahead of our clock are accepted (the peer's clock may lead).

Outgoing (``OutgoingStamps``): each frame is stamped ``max(last + 1, now)``: never behind the
clock, never reused; after a restart it starts at ``max(stored + 1, now)``.

Unsigned frames are refused (``Refusal.UNSIGNED``) for the ids ``SigningConfig.must_sign``
names: every id but ``accept_unsigned`` by default, or only ``require_signed`` when given (the
stub takes unsigned telemetry requests but never unsigned setpoints or commands).
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

from mavwire.errors import SigningKeyError
from mavwire.keys import SigningKey

__all__ = ["Refusal", "SigningConfig", "SignatureVerifier", "OutgoingStamps",
           "signing_timestamp_now", "Stream", "MAVLINK_IFLAG_SIGNED", "SIGNATURE_BLOCK_LEN",
           "EPOCH_2015", "STAMPS_PER_S"]

MAVLINK_IFLAG_SIGNED = 0x01
SIGNATURE_BLOCK_LEN = 13
#: 2015-01-01T00:00:00Z in Unix seconds (the MAVLink signing epoch).
EPOCH_2015 = 1420070400
#: Signing timestamps count 10 µs units.
STAMPS_PER_S = 100_000

#: (link id, system id, component id) of a signed stream.
Stream = tuple[int, int, int]
Clock = Callable[[], float]


class Refusal(str, enum.Enum):
    """Why a frame was refused by signing; the value is the drop-counter name."""

    UNSIGNED = "unsigned"
    BAD_SIGNATURE = "bad_signature"
    REPLAYED = "replayed"
    STALE_STREAM = "stale_stream"


def signing_timestamp_now(wall_time_s: float | None = None) -> int:
    """SPEC §9: the signing timestamp of a Unix time (10 µs units since 2015-01-01 UTC)."""
    t = time.time() if wall_time_s is None else wall_time_s
    return max(0, int((t - EPOCH_2015) * STAMPS_PER_S))


@dataclass(frozen=True)
class SigningConfig:
    """MAVLink 2 signing settings of one link end.

    ``key``: 32-byte shared secret. ``link_id``: 0..255, put into every signed frame we send.
    ``accept_unsigned``: ids accepted unsigned (empty by default). ``require_signed``: when
    given, only these ids must be signed (``accept_unsigned`` is then ignored).
    ``fresh_stream_window_s``: how far behind our clock a new stream's first stamp may be.
    ``state_path``: where the newest stamps are kept across restarts (``signing_state``);
    by default ``key.state_path`` for a key loaded from a file, none otherwise.
    ``persist``: False keeps nothing on disk. ``persist_period_s``: how often state is saved
    while running (it is also saved on close).
    """

    key: bytes = field(repr=False)
    link_id: int = 0
    accept_unsigned: frozenset[int] = frozenset()
    require_signed: frozenset[int] | None = None
    fresh_stream_window_s: float = 60.0
    state_path: Path | None = None
    persist: bool = True
    persist_period_s: float = 5.0

    def __post_init__(self) -> None:
        if not isinstance(self.key, (bytes, bytearray)) or len(self.key) != 32:
            raise SigningKeyError("signing key must be exactly 32 bytes")
        if not 0 <= int(self.link_id) <= 255:
            raise SigningKeyError(f"signing link id {self.link_id} is outside 0..255")
        if not (math.isfinite(self.fresh_stream_window_s) and self.fresh_stream_window_s >= 0):
            raise SigningKeyError(f"fresh stream window {self.fresh_stream_window_s!r} s must be "
                                  "a finite number >= 0")
        if not self.persist_period_s > 0:
            raise SigningKeyError(f"signing state period {self.persist_period_s!r} s must be > 0")
        if self.state_path is None and isinstance(self.key, SigningKey):
            object.__setattr__(self, "state_path", self.key.state_path)
        if self.state_path is not None:
            object.__setattr__(self, "state_path", Path(self.state_path))

    @property
    def persisted_at(self) -> Path | None:
        """The state file in use, or None when nothing is kept."""
        return self.state_path if self.persist else None

    def must_sign(self, msg_id: int) -> bool:
        """True when an unsigned frame of ``msg_id`` is refused."""
        if self.require_signed is not None:
            return msg_id in self.require_signed
        return msg_id not in self.accept_unsigned

    def __repr__(self) -> str:
        return (f"SigningConfig(key=<32 bytes>, link_id={self.link_id}, "
                f"state_path={self.persisted_at})")


class SignatureVerifier:
    """Check the signature block of complete incoming frames (see the module docstring).

    ``streams``: newest accepted stamp per stream, e.g. restored from the state file.
    ``clock``: Unix seconds (``time.time``; a fake one in tests).
    """

    def __init__(self, config: SigningConfig, streams: Mapping[Stream, int] | None = None,
                 clock: Clock = time.time) -> None:
        self._key = bytes(config.key)
        self._config = config
        self._window = int(config.fresh_stream_window_s * STAMPS_PER_S)
        self._clock = clock
        self.streams: dict[Stream, int] = dict(streams or {})
        self.newest_timestamp = max(self.streams.values(), default=0)

    def check(self, frame: bytes | bytearray | memoryview, msg_id: int) -> Refusal | None:
        """Why ``frame`` (one whole v1 or v2 frame) is refused, or ``None`` to accept it."""
        if frame[0] != 0xFD or not (frame[2] & MAVLINK_IFLAG_SIGNED):
            return Refusal.UNSIGNED if self._config.must_sign(msg_id) else None
        if len(frame) < 12 + SIGNATURE_BLOCK_LEN:
            return Refusal.BAD_SIGNATURE
        digest = hashlib.sha256(self._key + bytes(frame[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(frame[-6:])):
            return Refusal.BAD_SIGNATURE
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (frame[-13], frame[5], frame[6])
        last = self.streams.get(stream)
        if last is not None:
            if stamp <= last:
                return Refusal.REPLAYED
        else:
            reference = max(self.newest_timestamp, signing_timestamp_now(self._clock()))
            if stamp + self._window < reference:
                return Refusal.STALE_STREAM
        self.streams[stream] = stamp
        if stamp > self.newest_timestamp:
            self.newest_timestamp = stamp
        return None


class OutgoingStamps:
    """SPEC §9: our signing timestamps: ``max(last + 1, now)``, never behind the clock, never
    reused; ``restored`` is the newest stamp used before a restart (0: none)."""

    def __init__(self, restored: int = 0, clock: Clock = time.time) -> None:
        self._clock = clock
        self.last = int(restored)

    def next(self) -> int:
        """The stamp for the next frame (and remember it as used)."""
        now = signing_timestamp_now(self._clock())
        stamp = self.last + 1 if self.last >= now else now
        self.last = stamp
        return stamp
