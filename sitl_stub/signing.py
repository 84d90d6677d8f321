"""MAVLink 2 message signing for the stub: key files and incoming-signature verification.

Key file: 32 bytes raw, or 64 hex digits (whitespace ignored).  Signature (MAVLink 2 spec):
``sha256(key + frame[:-6])[:6]`` where the signature block is ``link_id (1) + timestamp (6,
10 us units since 2015-01-01) + signature (6)``.  Replay protection per stream
``(link_id, system, component)``: a timestamp must be newer than the last accepted one, and a
new stream must be at most one minute older than the newest timestamp seen.  Unlike
pymavlink's check, the timestamp is only recorded after the signature verified, so a forged
frame cannot poison a stream.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from pathlib import Path

from companion.errors import InputError

__all__ = ["SigningKeyError", "load_signing_key", "SignatureVerifier", "SIGNED_FLAG",
           "enable_outgoing_signing"]

SIGNED_FLAG = 0x01
_STAMP = struct.Struct("<IH")
_MINUTE = 60 * 100_000


class SigningKeyError(InputError):
    """A signing key file that cannot be used."""


def load_signing_key(path: str | Path) -> bytes:
    """Read a 32-byte key: raw bytes or 64 hex digits."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read signing key ({exc.strerror or exc})") from exc
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(data) == 32:
        return data
    raise SigningKeyError(
        f"{path}: signing key must be 32 raw bytes or 64 hex digits, got {len(data)} bytes")


def enable_outgoing_signing(mav, key: bytes, link_id: int = 0) -> None:
    """Make a pymavlink ``MAVLink`` codec sign every frame it packs (timestamp = now)."""
    import time
    mav.signing.secret_key = bytes(key)
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id
    epoch_2015 = 1420070400
    mav.signing.timestamp = max(mav.signing.timestamp, int((time.time() - epoch_2015) * 100_000))


class SignatureVerifier:
    """Classifies incoming MAVLink 2 frames: None (valid), or the reason it is refused."""

    def __init__(self, key: bytes):
        if len(key) != 32:
            raise SigningKeyError("signing key must be 32 bytes")
        self.key = bytes(key)
        self.streams: dict = {}
        self.newest = 0

    def check(self, frame: bytes | bytearray) -> str | None:
        """'unsigned', 'bad_signature', 'replay' or None for a frame with a valid signature."""
        if len(frame) < 13 or frame[0] != 0xFD or not frame[2] & SIGNED_FLAG:
            return "unsigned"
        expected = hashlib.sha256(self.key + bytes(frame[:-6])).digest()[:6]
        if not hmac.compare_digest(expected, bytes(frame[-6:])):
            return "bad_signature"
        link_id = frame[-13]
        lo, hi = _STAMP.unpack(bytes(frame[-12:-6]))
        stamp = lo + (hi << 32)
        key = (link_id, frame[5], frame[6])
        last = self.streams.get(key)
        if last is not None:
            if stamp <= last:
                return "replay"
        elif stamp + _MINUTE < self.newest:
            return "replay"
        self.streams[key] = stamp
        self.newest = max(self.newest, stamp)
        return None
