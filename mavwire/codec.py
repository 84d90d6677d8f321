"""The one MAVLink framer, checker and packer (pymavlink's message classes; no I/O).

``MavlinkCodec.feed(data, datagram)`` splits bytes into frames, checks each one (header,
length, CRC through pymavlink's ``decode``, signature when signing is on) and returns the
decoded messages with their raw frames. Nothing raises: every refused byte run or frame bumps
a counter in ``dropped`` by reason and parsing resumes at the next possible start byte.

Reasons counted in ``dropped``:
``garbage`` (runs of bytes before a start byte), ``bad_header`` (unknown incompat flags),
``truncated`` (a datagram ends inside a frame), ``oversized`` (payload longer than the
message's definition), ``unknown_message`` (id not in the dialect), ``bad_crc``,
``decode_error``, and with signing on the ``Refusal`` values ``unsigned``, ``bad_signature``,
``replayed``, ``stale_stream``.

Fast path (``wanted``): when a set of message ids is given, a frame of any other id is checked
(length, CRC with ``fastcrc``, signature) but never decoded into a Python object; its bytes are
listed in ``unread`` (for a ``.tlog``) until the next ``feed`` and counted in ``rx_unread``.

``encode(msg)`` packs a message with our system/component id, sequence number and, when a
``SigningConfig`` is given, a signature whose timestamp follows the clock (``signing``).
``close()`` saves the signing state (``signing_session``).
"""

from __future__ import annotations

import collections
import time
from types import ModuleType
from typing import Any

from mavwire.signing import SigningConfig
from mavwire.signing_session import SigningSession

try:
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx
except ImportError:  # pragma: no cover - fastcrc comes with pymavlink's recommended install
    _mcrf4xx = None

__all__ = ["MavlinkCodec", "load_dialect"]

_V2, _V1 = 0xFD, 0xFE
_V2_HEADER, _V1_HEADER = 10, 6


def load_dialect(name: str = "common") -> ModuleType:
    """The pymavlink MAVLink 2 dialect module (``common`` or ``ardupilotmega``)."""
    if name == "common":
        from pymavlink.dialects.v20 import common as dialect
    elif name == "ardupilotmega":
        from pymavlink.dialects.v20 import ardupilotmega as dialect
    else:
        raise ValueError(f"unsupported MAVLink dialect {name!r} (common or ardupilotmega)")
    return dialect


class _Sink:
    """A ``file`` for pymavlink's MAVLink object; we never let it write."""

    def write(self, _data: bytes) -> None:  # pragma: no cover - never called
        raise RuntimeError("MavlinkCodec writes through the transport only")


class MavlinkCodec:
    """Framing, checking and packing of MAVLink frames (see module docstring).

    ``signing_clock``: Unix seconds for signing stamps and windows (a fake one in tests).
    ``wanted``: message ids to decode; ``None`` decodes every frame.
    """

    def __init__(self, source_system: int, source_component: int,
                 signing: SigningConfig | None = None, dialect: str = "common",
                 signing_clock=time.time, wanted: frozenset[int] | None = None) -> None:
        if not (1 <= source_system <= 255 and 0 <= source_component <= 255):
            raise ValueError("system id must be 1..255 and component id 0..255")
        self.dialect = load_dialect(dialect)
        self._rx = self.dialect.MAVLink(_Sink(), 0, 0)
        self._rx.robust_parsing = True
        self._tx = self.dialect.MAVLink(_Sink(), source_system, source_component)
        self._map = self.dialect.mavlink_map
        self._table: dict[int, tuple[int, bytes]] = {}   # id -> (largest payload, CRC_EXTRA byte)
        self._MAVError = self.dialect.MAVError
        self.signing = signing
        self.session = (SigningSession(signing, source_system, source_component, signing_clock)
                        if signing is not None else None)
        if signing is not None:
            self._tx.signing.secret_key = bytes(signing.key)
            self._tx.signing.link_id = int(signing.link_id)
            self._tx.signing.sign_outgoing = True
        self.wanted = wanted
        self.unread: list[bytes] = []
        self._stream = bytearray()
        self.dropped: collections.Counter[str] = collections.Counter()
        self.rx_frames = 0
        self.rx_unread = 0
        self.tx_frames = 0

    @property
    def source_system(self) -> int:
        return self._tx.srcSystem

    @property
    def source_component(self) -> int:
        return self._tx.srcComponent

    @property
    def mav(self) -> Any:
        """pymavlink's sending ``MAVLink`` object (ids, sequence number) for fast packers."""
        return self._tx

    @property
    def verifier(self):
        """The ``SignatureVerifier`` in use, or None without signing."""
        return self.session.verifier if self.session is not None else None

    # ------------------------------------------------------------------ sending
    def encode(self, msg: Any) -> bytes:
        """Pack ``msg`` (a pymavlink message object) as one MAVLink 2 frame."""
        tx = self._tx
        if self.session is not None:
            tx.signing.timestamp = self.session.next_stamp()
        frame = msg.pack(tx)
        tx.seq = (tx.seq + 1) & 0xFF
        self.tx_frames += 1
        return frame

    # ------------------------------------------------------------------ receiving
    def feed(self, data: bytes, datagram: bool = True) -> list[tuple[Any, bytes]]:
        """Messages (with their raw frames) found in ``data``.

        ``datagram=True``: ``data`` is a whole UDP datagram; a frame cut at its end is
        counted ``truncated`` and dropped. ``False``: a byte stream (TCP, serial); an
        incomplete frame at the end waits for more bytes.
        """
        if datagram:
            buf = data if isinstance(data, (bytes, bytearray)) else bytes(data)
        else:
            self._stream += data
            buf = self._stream
        out: list[tuple[Any, bytes]] = []
        if self.unread:
            self.unread = []
        wanted = self.wanted
        session = self.session
        table = self._table
        n = len(buf)
        pos = 0
        while pos < n:
            b = buf[pos]
            if b != _V2 and b != _V1:
                nxt_candidates = [i for i in (buf.find(b"\xfd", pos), buf.find(b"\xfe", pos))
                                  if i >= 0]
                nxt = min(nxt_candidates) if nxt_candidates else n
                self.dropped["garbage"] += 1
                pos = nxt
                continue
            v2 = b == _V2
            hlen = _V2_HEADER if v2 else _V1_HEADER
            if n - pos < 3:
                if datagram:
                    self.dropped["truncated"] += 1
                    pos = n
                break
            plen = buf[pos + 1]
            signed = False
            if v2:
                flags = buf[pos + 2]
                if flags & ~0x01:
                    self.dropped["bad_header"] += 1
                    pos += 1
                    continue
                signed = bool(flags & 0x01)
            flen = hlen + plen + 2 + (13 if signed else 0)
            if n - pos < flen:
                if datagram:
                    self.dropped["truncated"] += 1
                    pos += 1
                    continue
                break
            if v2:
                msg_id = buf[pos + 7] | (buf[pos + 8] << 8) | (buf[pos + 9] << 16)
            else:
                msg_id = buf[pos + 5]
            info = table.get(msg_id)
            if info is None:
                info = self._info(msg_id)
                if info is None:
                    self.dropped["unknown_message"] += 1
                    pos += flen
                    continue
            if plen > info[0]:
                self.dropped["oversized"] += 1
                pos += 1
                continue
            # one whole-datagram frame is the datagram itself (no copy)
            frame = buf if flen == n and type(buf) is bytes else bytes(buf[pos:pos + flen])
            if wanted is not None and msg_id not in wanted and _mcrf4xx is not None:
                msg = None          # nobody reads it: check the CRC, build no object
                end = hlen + plen
                if _mcrf4xx(info[1], _mcrf4xx(frame[1:end])) != frame[end] | (frame[end + 1] << 8):
                    self.dropped["bad_crc"] += 1
                    pos += 1
                    continue
            else:
                try:
                    msg = self._rx.decode(bytearray(frame))
                except self._MAVError as exc:
                    self.dropped["bad_crc" if "CRC" in str(exc) else "decode_error"] += 1
                    pos += 1
                    continue
                except Exception:  # noqa: BLE001 - hostile input must never escape the parser
                    self.dropped["decode_error"] += 1
                    pos += 1
                    continue
            pos += flen
            if session is not None:
                refused = session.check(frame, msg_id)
                if refused is not None:
                    self.dropped[refused.value] += 1
                    continue
            if msg is None:
                self.rx_unread += 1
                self.unread.append(frame)
            else:
                self.rx_frames += 1
                out.append((msg, frame))
        if not datagram:
            del self._stream[:pos]
        return out

    def _info(self, msg_id: int) -> tuple[int, bytes] | None:
        """(largest payload, CRC_EXTRA byte) of a message id of the dialect, kept in a table."""
        msgtype = self._map.get(msg_id)
        if msgtype is None:
            return None
        info = self._table[msg_id] = (msgtype.unpacker.size, bytes((msgtype.crc_extra,)))
        return info

    def reset_stream(self) -> None:
        """Forget buffered stream bytes (after a reconnect)."""
        self._stream.clear()

    def close(self) -> None:
        """Save the signing state (newest stamps in and out); idempotent."""
        if self.session is not None:
            self.session.close()
