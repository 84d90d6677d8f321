"""MAVLink 2 message signing: key loading, outgoing timestamps, incoming verification.

A signed MAVLink 2 frame ends with a 13-byte block: link id (1 byte), timestamp (6 bytes,
little-endian, units of 10 microseconds since 2015-01-01 00:00 UTC) and the first 6 bytes of
``sha256(secret_key + frame_without_those_6_bytes)``.

The key is 32 bytes, read from a file (raw 32 bytes, or 64 hex digits with optional white
space) or from an environment variable (64 hex digits); never from the command line, and the
key never appears in a message or a repr.

``SignatureVerifier`` checks incoming frames itself (rather than pymavlink's check, which
records a stream's timestamp *before* checking the signature, so one forged frame with a
future timestamp could block the genuine stream): signature first, then the timestamp must
increase per (link id, system, component) stream, and a new stream may be at most one minute
behind the newest timestamp seen (the MAVLink signing rule).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from companion.mavlink_io.errors import SigningKeyError

__all__ = [
    "SigningConfig",
    "SignatureVerifier",
    "load_key_file",
    "load_key_env",
    "signing_timestamp_now",
    "MAVLINK_IFLAG_SIGNED",
    "SIGNATURE_BLOCK_LEN",
]

MAVLINK_IFLAG_SIGNED = 0x01
SIGNATURE_BLOCK_LEN = 13
#: 2015-01-01T00:00:00Z in Unix seconds (MAVLink signing epoch).
_EPOCH_2015 = 1420070400
#: A new stream may start at most this far behind the newest timestamp (10 us units = 60 s).
_NEW_STREAM_WINDOW = 6_000_000


def signing_timestamp_now(wall_time_s: float | None = None) -> int:
    """Current MAVLink signing timestamp (10 us units since 2015-01-01 UTC)."""
    t = time.time() if wall_time_s is None else wall_time_s
    return max(0, int((t - _EPOCH_2015) * 100_000))


def _parse_key(data: bytes, where: str) -> bytes:
    if len(data) == 32:
        return bytes(data)
    text = data.decode("ascii", errors="replace").strip()
    compact = "".join(text.split())
    if len(compact) == 64:
        try:
            return bytes.fromhex(compact)
        except ValueError:
            pass
    raise SigningKeyError(
        f"{where}: signing key must be 32 raw bytes or 64 hex digits "
        f"(got {len(data)} bytes)"
    )


def load_key_file(path: str | Path) -> bytes:
    """Read a 32-byte signing key from ``path`` (raw bytes or hex); ``SigningKeyError`` if not."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read signing key ({exc.strerror or exc})") from exc
    return _parse_key(data, str(path))


def load_key_env(name: str, environ: dict | None = None) -> bytes:
    """Read a 64-hex-digit signing key from the environment variable ``name``."""
    env = os.environ if environ is None else environ
    value = env.get(name)
    if value is None or not value.strip():
        raise SigningKeyError(f"environment variable {name}: no signing key set")
    return _parse_key(value.encode("utf-8", errors="replace"), f"environment variable {name}")


@dataclass(frozen=True)
class SigningConfig:
    """MAVLink 2 signing settings of one link end.

    ``key``: 32-byte shared secret. ``link_id``: 0..255, put into every signed frame we send.
    ``accept_unsigned``: message ids accepted unsigned even when signing is on (empty by
    default; e.g. ``{0}`` would let unsigned HEARTBEATs through — not recommended).
    """

    key: bytes = field(repr=False)
    link_id: int = 0
    accept_unsigned: frozenset[int] = frozenset()

    def __post_init__(self) -> None:
        if not isinstance(self.key, (bytes, bytearray)) or len(self.key) != 32:
            raise SigningKeyError("signing key must be exactly 32 bytes")
        if not 0 <= int(self.link_id) <= 255:
            raise SigningKeyError(f"signing link id {self.link_id} is outside 0..255")

    def __repr__(self) -> str:
        return f"SigningConfig(key=<32 bytes>, link_id={self.link_id})"


class SignatureVerifier:
    """Verify the signature block of complete incoming MAVLink 2 frames.

    ``check(frame)`` returns ``None`` for an acceptable frame or the reason it is refused:
    ``"unsigned"``, ``"bad_signature"`` or ``"replayed"``.
    """

    def __init__(self, config: SigningConfig) -> None:
        self._key = bytes(config.key)
        self._accept_unsigned = config.accept_unsigned
        self._streams: dict[tuple[int, int, int], int] = {}
        self.newest_timestamp = signing_timestamp_now()

    def check(self, frame: bytes | bytearray | memoryview, msg_id: int) -> str | None:
        """Reason to refuse ``frame`` (a whole v1 or v2 frame), or ``None`` to accept it."""
        if frame[0] != 0xFD or not (frame[2] & MAVLINK_IFLAG_SIGNED):
            return None if msg_id in self._accept_unsigned else "unsigned"
        if len(frame) < 12 + SIGNATURE_BLOCK_LEN:
            return "bad_signature"
        digest = hashlib.sha256(self._key + bytes(frame[:-6])).digest()[:6]
        if not hmac.compare_digest(digest, bytes(frame[-6:])):
            return "bad_signature"
        link_id = frame[-13]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, frame[5], frame[6])
        last = self._streams.get(stream)
        if last is not None:
            if stamp <= last:
                return "replayed"
        elif stamp + _NEW_STREAM_WINDOW < self.newest_timestamp:
            return "replayed"
        self._streams[stream] = stamp
        if stamp > self.newest_timestamp:
            self.newest_timestamp = stamp
        return None
