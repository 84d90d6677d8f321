"""Asyncio MAVLink transport: UDP (datagram endpoint), TCP (stream), serial (non-blocking fd).

``await MavlinkTransport.open(url, ...)`` opens the link described by a ``MavlinkUrl`` (or a
URL string). Received bytes go through ``mavwire``'s ``MavlinkCodec`` (framing, CRC, signing
checks, counted drops — nothing raises into the event loop) and each accepted message is handed
to the message handler set with ``set_message_handler`` (``handler(msg)``) and to the one set
with ``set_timed_message_handler`` (``handler(msg, recv_kernel_ns, recv_monotonic_s)``);
``set_batch_end_handler`` is called once the datagrams of one wake-up are delivered.

Receive time: UDP datagrams are read with ``recvmsg`` and the kernel's ``SO_TIMESTAMPNS``
stamp (``mavwire.rxtime``): ``recv_kernel_ns`` is the Unix time in ns at which the datagram
reached the socket, ``recv_monotonic_s`` the same instant on ``time.monotonic``'s scale. TCP,
serial and systems without the option use the time of the read. The stamps of the datagram
being delivered are also in ``rx_kernel_ns`` / ``rx_monotonic_s`` while its handlers run. ``send(msg)`` packs and writes one message
without blocking; it returns ``False`` (and counts ``tx_no_peer``) when a listening link has
not heard from its peer yet.

Peer learning (like MAVSDK): a listening UDP link (``udpin``) replies to the address of the
first datagram that carried a valid frame, and stays with it (``follow_peer=True`` follows
the latest valid sender instead). Frames from other addresses are still parsed.

Frame observers (``add_frame_observer(cb)``) are called as ``cb(direction, wall_time_s,
frame)`` with ``direction`` ``"rx"`` or ``"tx"``, the Unix time in seconds (for ``rx`` the
datagram's arrival at the socket) and the raw frame, for every accepted incoming frame (also
those the codec's ``wanted`` fast path did not decode) and every sent frame (a ``.tlog``).

Serial: a POSIX tty in raw mode (``serial_tty``) read with ``loop.add_reader``.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import os
import socket
import time
from typing import Any, Callable

from companion.mavlink_io.errors import LinkError
from companion.mavlink_io.serial_tty import open_serial_fd
from mavwire.codec import MavlinkCodec
from mavwire.rxtime import DatagramReader
from mavwire.signing import SigningConfig
from mavwire.urls import MavlinkUrl, parse_url

__all__ = ["MavlinkTransport", "FrameObserver"]

log = logging.getLogger(__name__)

FrameObserver = Callable[[str, float, bytes], None]
MessageHandler = Callable[[Any], None]
#: ``handler(msg, recv_kernel_ns, recv_monotonic_s)``
TimedMessageHandler = Callable[[Any, int, float], None]
_READS_PER_WAKEUP = 64


class _Stream(asyncio.Protocol):
    def __init__(self, owner: "MavlinkTransport") -> None:
        self.owner = owner
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        self.owner._on_stream_connected(self)

    def data_received(self, data: bytes) -> None:
        self.owner._on_bytes(data)

    def connection_lost(self, exc: Exception | None) -> None:
        self.owner._on_stream_lost(self)


class MavlinkTransport:
    """One MAVLink link end; see the module docstring. Create with ``await open(...)``."""

    def __init__(self, url: MavlinkUrl, codec: MavlinkCodec, follow_peer: bool = False) -> None:
        self.url = url
        self.codec = codec
        self.follow_peer = follow_peer
        self.peer: Any = None
        self.local_address: Any = None
        self.counters: collections.Counter[str] = collections.Counter()
        self._handler: MessageHandler | None = None
        self._timed_handler: TimedMessageHandler | None = None
        self._batch_end: Callable[[], None] | None = None
        self._observers: list[FrameObserver] = []
        self._udp: socket.socket | None = None
        self._reader: DatagramReader | None = None
        self._udp_pending: collections.deque = collections.deque()
        self.rx_kernel_ns = 0
        self.rx_monotonic_s = 0.0
        self._stream: _Stream | None = None
        self._server: asyncio.AbstractServer | None = None
        self._fd: int | None = None
        self._pending = bytearray()
        self._loop: asyncio.AbstractEventLoop | None = None
        self.closed = False

    # ------------------------------------------------------------------ opening
    @classmethod
    async def open(cls, url: str | MavlinkUrl, source_system: int = 1,
                   source_component: int = 191, signing: SigningConfig | None = None,
                   dialect: str = "common", follow_peer: bool = False) -> "MavlinkTransport":
        """Open ``url``; ``LinkError`` if the socket/device cannot be opened.

        ``source_system``/``source_component``: our MAVLink ids (191 = onboard computer).
        """
        if isinstance(url, str):
            url = parse_url(url)
        self = cls(url, MavlinkCodec(source_system, source_component, signing, dialect),
                   follow_peer)
        self._loop = asyncio.get_running_loop()
        try:
            if url.kind == "udpin":
                await self._open_udp(url.host, url.port)
            elif url.kind == "udpout":
                await self._open_udp("0.0.0.0" if ":" not in url.host else "::", 0)
                self.peer = (url.host, url.port)
                infos = await self._loop.getaddrinfo(
                    url.host, url.port, type=socket.SOCK_DGRAM,
                    family=socket.AF_INET6 if ":" in url.host else socket.AF_INET)
                if infos:
                    self.peer = infos[0][4][:2]
            elif url.kind == "tcpout":
                await self._loop.create_connection(lambda: _Stream(self), url.host, url.port)
            elif url.kind == "tcpin":
                self._server = await self._loop.create_server(lambda: _Stream(self),
                                                              url.host, url.port)
            elif url.kind == "serial":
                self._open_serial(url)
        except OSError as exc:
            raise LinkError(f"cannot open MAVLink link {url.text}: {exc.strerror or exc}") from exc
        if self._udp is not None:
            self.local_address = self._udp.getsockname()
        elif self._server is not None:
            self.local_address = self._server.sockets[0].getsockname()
        return self

    async def _open_udp(self, host: str, port: int) -> None:
        assert self._loop is not None
        infos = await self._loop.getaddrinfo(host, port, type=socket.SOCK_DGRAM,
                                             flags=socket.AI_PASSIVE)
        family, _, _, _, addr = infos[0]
        sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            sock.setblocking(False)
            sock.bind(addr)
        except OSError:
            sock.close()
            raise
        self._udp = sock
        self._reader = DatagramReader(sock)
        self._loop.add_reader(sock.fileno(), self._on_udp_readable)

    def _open_serial(self, url: MavlinkUrl) -> None:
        fd = open_serial_fd(url)
        self._fd = fd
        self.peer = url.device
        assert self._loop is not None
        self._loop.add_reader(fd, self._on_serial_readable)

    # ------------------------------------------------------------------ hooks
    def set_message_handler(self, handler: MessageHandler | None) -> None:
        """Call ``handler(msg)`` for every accepted incoming message (pymavlink object)."""
        self._handler = handler

    def set_batch_end_handler(self, handler: Callable[[], None] | None) -> None:
        """Call ``handler()`` after each read batch (all datagrams ready at one wake-up, or
        one stream read) has been delivered."""
        self._batch_end = handler

    def set_timed_message_handler(self, handler: TimedMessageHandler | None) -> None:
        """Call ``handler(msg, recv_kernel_ns, recv_monotonic_s)`` for every accepted message:
        when its datagram reached the socket (module docstring)."""
        self._timed_handler = handler

    def add_frame_observer(self, observer: FrameObserver) -> None:
        """Call ``observer(direction, wall_time_s, frame)`` for each frame in and out."""
        self._observers.append(observer)

    def remove_frame_observer(self, observer: FrameObserver) -> None:
        if observer in self._observers:
            self._observers.remove(observer)

    @property
    def dropped(self) -> collections.Counter[str]:
        """Incoming frames/byte runs refused, by reason (see ``codec`` module)."""
        return self.codec.dropped

    # ------------------------------------------------------------------ receiving
    def _on_udp_readable(self) -> None:
        reader = self._reader
        assert reader is not None
        for _ in range(_READS_PER_WAKEUP):
            try:
                data, addr, kernel_ns, mono = reader.read()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                # ICMP port unreachable etc.: the peer is not there (yet); not fatal.
                self.counters["socket_errors"] += 1
                continue
            self._on_datagram(data, addr, kernel_ns, mono)
        self._end_batch()

    def _end_batch(self) -> None:
        if self._batch_end is not None:
            try:
                self._batch_end()
            except Exception:  # noqa: BLE001 - keep the link alive; the bug is logged
                self.counters["handler_errors"] += 1
                log.exception("MAVLink batch handler failed")

    def _on_datagram(self, data: bytes, addr: Any, kernel_ns: int | None = None,
                     mono: float | None = None) -> None:
        self.counters["rx_datagrams"] += 1
        items = self.codec.feed(data, datagram=True)
        if items and self.url.kind == "udpin" and (
                self.peer is None or (self.follow_peer and addr != self.peer)):
            self.peer = addr
        if kernel_ns is None or mono is None:
            kernel_ns, mono = time.time_ns(), time.monotonic()
        self._deliver(items, kernel_ns, mono)

    def _on_bytes(self, data: bytes) -> None:
        self._deliver(self.codec.feed(data, datagram=False), time.time_ns(), time.monotonic())
        self._end_batch()

    def _observe_rx(self, frame: bytes, wall_s: float) -> None:
        for obs in self._observers:
            try:
                obs("rx", wall_s, frame)
            except Exception:  # noqa: BLE001 - a logging failure must not stop the link
                self.counters["observer_errors"] += 1
                log.exception("frame observer failed")

    def _deliver(self, items: list, kernel_ns: int, mono: float) -> int:
        unread = self.codec.unread
        if not items and not unread:
            return 0
        self.rx_kernel_ns, self.rx_monotonic_s = kernel_ns, mono
        observing = bool(self._observers)
        wall_s = kernel_ns * 1e-9
        if observing:
            for frame in unread:
                self._observe_rx(frame, wall_s)
        for msg, frame in items:
            if observing:
                self._observe_rx(frame, wall_s)
            for handler, timed in ((self._handler, False), (self._timed_handler, True)):
                if handler is None:
                    continue
                try:
                    if timed:
                        handler(msg, kernel_ns, mono)
                    else:
                        handler(msg)
                except Exception:  # noqa: BLE001 - keep the link alive; the bug is logged
                    self.counters["handler_errors"] += 1
                    log.exception("MAVLink message handler failed on %s", msg.get_type())
        return len(items)

    def _on_serial_readable(self) -> None:
        assert self._fd is not None
        try:
            data = os.read(self._fd, 4096)
        except BlockingIOError:
            return
        except OSError as exc:
            self.counters["socket_errors"] += 1
            log.warning("serial read failed on %s: %s", self.url.device, exc)
            return
        if data:
            self._on_bytes(data)

    def _on_stream_connected(self, stream: _Stream) -> None:
        if self._stream is not None and self._stream.transport is not None:
            self._stream.transport.close()  # tcpin: the newest client wins
        self._stream = stream
        self.codec.reset_stream()
        self.peer = stream.transport.get_extra_info("peername") if stream.transport else None

    def _on_stream_lost(self, stream: _Stream) -> None:
        if self._stream is stream:
            self._stream = None
            self.peer = None
            self.counters["disconnects"] += 1

    # ------------------------------------------------------------------ sending
    def send(self, msg: Any) -> bool:
        """Pack and write ``msg`` now (never blocks). False if there is no peer yet."""
        if self.closed or self.peer is None:
            self.counters["tx_no_peer" if not self.closed else "tx_closed"] += 1
            return False
        frame = self.codec.encode(msg)
        return self.send_frame(frame)

    def send_frame(self, frame: bytes) -> bool:
        """Write one already packed frame (observers see it). False if closed or no peer."""
        if self.closed or self.peer is None:
            self.counters["tx_no_peer" if not self.closed else "tx_closed"] += 1
            return False
        try:
            if self._udp is not None:
                self._send_udp(frame)
            elif self._stream is not None and self._stream.transport is not None:
                self._stream.transport.write(frame)
            elif self._fd is not None:
                self._write_serial(frame)
            else:
                self.counters["tx_no_peer"] += 1
                return False
        except (OSError, TypeError, AttributeError) as exc:  # AttributeError: socket gone
            self.counters["socket_errors"] += 1
            log.debug("send failed: %s", exc)
            return False
        self.counters["tx_frames"] += 1
        if self._observers:
            now = time.time()
            for obs in self._observers:
                try:
                    obs("tx", now, frame)
                except Exception:  # noqa: BLE001
                    self.counters["observer_errors"] += 1
                    log.exception("frame observer failed")
        return True

    def _send_udp(self, frame: bytes) -> None:
        assert self._udp is not None and self._loop is not None
        if self._udp_pending:
            self._udp_pending.append((frame, self.peer))
            return
        try:
            self._udp.sendto(frame, self.peer)
        except BlockingIOError:   # send buffer full: keep the order, send when writable
            self._udp_pending.append((frame, self.peer))
            self._loop.add_writer(self._udp.fileno(), self._flush_udp)

    def _flush_udp(self) -> None:
        assert self._udp is not None and self._loop is not None
        while self._udp_pending:
            frame, peer = self._udp_pending[0]
            try:
                self._udp.sendto(frame, peer)
            except BlockingIOError:
                return
            except OSError:
                self.counters["socket_errors"] += 1
            self._udp_pending.popleft()
        self._loop.remove_writer(self._udp.fileno())

    def _write_serial(self, frame: bytes) -> None:
        assert self._fd is not None and self._loop is not None
        if self._pending:
            self._pending += frame
            return
        try:
            n = os.write(self._fd, frame)
        except BlockingIOError:
            n = 0
        if n < len(frame):
            self._pending += frame[n:]
            self._loop.add_writer(self._fd, self._flush_serial)

    def _flush_serial(self) -> None:
        assert self._fd is not None and self._loop is not None
        try:
            n = os.write(self._fd, self._pending)
        except BlockingIOError:
            return
        except OSError:
            self.counters["socket_errors"] += 1
            n = len(self._pending)
        del self._pending[:n]
        if not self._pending:
            self._loop.remove_writer(self._fd)

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Close the socket/device; idempotent."""
        if self.closed:
            return
        self.closed = True
        self.codec.close()
        if self._udp is not None and self._loop is not None:
            self._loop.remove_reader(self._udp.fileno())
            if self._udp_pending:
                self._loop.remove_writer(self._udp.fileno())
            self._udp.close()
        if self._stream is not None and self._stream.transport is not None:
            self._stream.transport.close()
        if self._server is not None:
            self._server.close()
        if self._fd is not None and self._loop is not None:
            self._loop.remove_reader(self._fd)
            if self._pending:
                self._loop.remove_writer(self._fd)
            os.close(self._fd)
            self._fd = None
