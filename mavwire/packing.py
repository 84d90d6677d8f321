"""Fast MAVLink 2 packing of hot telemetry messages (pose at 50+ Hz, x100 real time).

pymavlink builds a message object, sorts fields and runs its CRC per call (~15 us); here the
payload is packed straight from wire-ordered values with the message class's own ``struct``
(``unpacker``), trailing zeros are truncated as MAVLink 2 requires, and the CRC
(CRC-16/MCRF4XX over header[1:] + payload + crc_extra) comes from ``fastcrc``.  Unsigned frames
only: with a signing key, ``MavlinkCodec.encode`` (pymavlink's signed packing) is used instead.
"""

from __future__ import annotations

import struct

from pymavlink.generator.mavcrc import x25crc

try:
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx
except ImportError:  # pragma: no cover - fastcrc ships with pymavlink's recommended install
    _mcrf4xx = None

__all__ = ["FrameWriter"]

_HDR = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")


def _crc(data: bytes) -> int:
    if _mcrf4xx is not None:
        return _mcrf4xx(data)
    return x25crc(data).crc


class FrameWriter:
    """Packs unsigned MAVLink 2 frames sharing ``mav``'s sequence number and ids."""

    def __init__(self, mav):
        self.mav = mav

    def frame(self, cls, *wire_values) -> bytes:
        """Frame of message class ``cls`` from its fields in wire order (arrays flattened)."""
        payload = cls.unpacker.pack(*wire_values)
        n = len(payload)
        while n > 1 and payload[n - 1] == 0:
            n -= 1
        if n != len(payload):
            payload = payload[:n]
        mav = self.mav
        seq = mav.seq
        mav.seq = (seq + 1) & 0xFF
        mid = cls.id
        hdr = _HDR.pack(0xFD, n, 0, 0, seq, mav.srcSystem, mav.srcComponent, mid & 0xFFFF, mid >> 16)
        crc = _crc(hdr[1:] + payload + bytes((cls.crc_extra,)))
        return hdr + payload + _CRC.pack(crc)
