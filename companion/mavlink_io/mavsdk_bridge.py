"""Raw-bytes bridge: MAVSDK's core speaks through our ``MavlinkTransport``.

MAVSDK v4's native binding embeds the C++ core in-process (``libcmavsdk.so``; no
``mavsdk_server`` to start). Given a ``raw://`` connection it hands every frame it wants to
send to a callback (on its own thread) and takes received frames from
``pass_received_raw_bytes``. Bridging that to our transport means the MAVSDK backend gets the
same socket handling, frame observers (``.tlog``), drop counters, hostile-input filtering and
MAVLink 2 signing as the pymavlink backend: MAVSDK only ever sees frames our codec accepted.

With signing on, MAVSDK's outgoing frames (unsigned) are decoded and re-packed by our codec,
so they carry our signature and sequence numbers; incoming signed frames are verified by our
codec and passed to MAVSDK with the signature block stripped (re-packed unsigned, same
source ids and sequence), because MAVSDK itself has no key. The accepted frames of one read
(``set_batch_end_handler``) reach MAVSDK in one call.

Frames of ``NOT_FOR_MAVSDK`` are not passed (issue 13): the pose and sensor streams the backend
reads from the raw frames itself, which no MAVSDK plugin it uses needs (armed, flight mode,
landed state and status text come from HEARTBEAT, EXTENDED_SYS_STATE and STATUSTEXT; commands,
parameters and offboard from their acks). MAVSDK's core parsed ~6 frames per pose for nothing;
most reads now make no call into it at all.
"""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from companion.mavlink_io.transport import MavlinkTransport

__all__ = ["RawBridge", "NOT_FOR_MAVSDK"]

#: ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED, HIGHRES_IMU, ODOMETRY (ids, common.xml)
NOT_FOR_MAVSDK = frozenset({30, 31, 32, 105, 331})

log = logging.getLogger(__name__)


class _Sink:
    def write(self, _data: bytes) -> None:  # pragma: no cover
        raise RuntimeError("not used")


class RawBridge:
    """Connect a ``mavsdk.Mavsdk`` (sync object, ``raw://`` connection) to a transport."""

    def __init__(self, mavsdk_core: Any, transport: MavlinkTransport,
                 loop: asyncio.AbstractEventLoop) -> None:
        self._core = mavsdk_core
        self._transport = transport
        self._loop = loop
        self._signing = transport.codec.signing is not None
        dialect = transport.codec.dialect
        self._tx_parser = dialect.MAVLink(_Sink(), 0, 0)
        self._tx_parser.robust_parsing = True
        self._strip = dialect.MAVLink(_Sink(), 0, 0)
        self.to_vehicle = 0
        self.to_mavsdk = 0
        self.closed = False
        self._connection = mavsdk_core.add_any_connection_with_handle("raw://")
        self._subscription = mavsdk_core.subscribe_raw_bytes_to_be_sent(self._from_mavsdk)
        self._rx: list[bytes] = []
        transport.add_frame_observer(self._observe)
        transport.set_batch_end_handler(self._pass_batch)

    # MAVSDK thread -> event loop
    def _from_mavsdk(self, data: bytes) -> None:
        if self.closed:
            return
        try:
            self._loop.call_soon_threadsafe(self._send, bytes(data))
        except RuntimeError:  # loop closed during shutdown
            pass

    def _send(self, data: bytes) -> None:
        if self.closed or self._transport.closed:
            return
        if not self._signing:
            self._transport.send_frame(data)
            self.to_vehicle += 1
            return
        for msg in self._tx_parser.parse_buffer(data) or []:
            if msg.get_type() == "BAD_DATA":
                self._transport.counters["mavsdk_bad_frames"] += 1
                continue
            self._transport.send(msg)
            self.to_vehicle += 1

    # transport (event loop) -> MAVSDK
    def _observe(self, direction: str, _wall: float, frame: bytes) -> None:
        if direction != "rx" or self.closed:
            return
        v2 = frame[0] == 0xFD
        if (frame[7] | (frame[8] << 8) | (frame[9] << 16) if v2 else frame[5]) in NOT_FOR_MAVSDK:
            return
        if v2 and frame[2] & 0x01:
            frame = self._unsigned_copy(frame)
            if frame is None:
                return
        self._rx.append(frame)

    def _pass_batch(self) -> None:
        """The frames of one read, in order, in one call (each call copies into a new ctypes
        array type: per frame that was most of the bridge's CPU)."""
        if not self._rx or self.closed:
            return
        frames, self._rx = self._rx, []
        self._core.pass_received_raw_bytes(b"".join(frames))
        self.to_mavsdk += len(frames)

    def _unsigned_copy(self, frame: bytes) -> bytes | None:
        try:
            msg = self._strip.decode(bytearray(frame))
        except Exception:  # noqa: BLE001 - already checked by the codec; be safe anyway
            return None
        self._strip.srcSystem = msg.get_srcSystem()
        self._strip.srcComponent = msg.get_srcComponent()
        self._strip.seq = msg.get_seq()
        return bytes(msg.pack(self._strip))

    def close(self) -> None:
        """Stop bridging (idempotent); the MAVSDK core is destroyed by its owner."""
        if self.closed:
            return
        self.closed = True
        self._transport.remove_frame_observer(self._observe)
        self._transport.set_batch_end_handler(None)
        try:
            self._core.unsubscribe_raw_bytes_to_be_sent(self._subscription)
            self._core.remove_connection(self._connection)
        except Exception:  # noqa: BLE001 - MAVSDK may already be gone
            log.debug("MAVSDK raw bridge close failed", exc_info=True)
