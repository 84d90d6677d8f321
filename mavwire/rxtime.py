"""When a datagram reached the socket: the kernel's receive timestamp, read with ``recvmsg``.

``DatagramReader(sock)`` turns on ``SO_TIMESTAMPNS`` (Linux) on a UDP socket; ``read()`` returns
``(data, addr, recv_kernel_ns, recv_monotonic_s)``:

- ``recv_kernel_ns``: Unix time in ns (``CLOCK_REALTIME``) at which the kernel queued the
  datagram; where the option or its control message is missing, ``time.time_ns()`` at the read;
- ``recv_monotonic_s``: the same instant on ``time.monotonic``'s scale (the kernel stamp's age,
  measured at the read, subtracted from ``time.monotonic()``), never later than the read.

``kernel`` tells whether kernel stamps are on. ``read`` raises ``BlockingIOError`` when nothing
is waiting and ``OSError`` as ``recvmsg`` does.
"""

from __future__ import annotations

import socket
import struct
import sys
import time

__all__ = ["DatagramReader", "MAX_DATAGRAM"]

MAX_DATAGRAM = 65535
_TIMESPEC = struct.Struct("@ll")       # struct timespec {time_t tv_sec; long tv_nsec;}
# Python names the option on few builds; Linux's value (asm-generic, x86 and ARM alike) is 35,
# SO_TIMESTAMPNS_OLD, whose control message carries the native ``struct timespec``.
_LINUX_SO_TIMESTAMPNS = 35
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS",
                          _LINUX_SO_TIMESTAMPNS if sys.platform.startswith("linux") else None)
_SCM_TIMESTAMPNS = getattr(socket, "SCM_TIMESTAMPNS", _SO_TIMESTAMPNS)


class DatagramReader:
    """Reads datagrams with their receive time (see the module docstring)."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.kernel = False
        if _SO_TIMESTAMPNS is not None and hasattr(sock, "recvmsg"):
            try:
                sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
                self.kernel = True
            except OSError:
                self.kernel = False
        self._ancsize = socket.CMSG_SPACE(_TIMESPEC.size) if self.kernel else 0

    def read(self) -> tuple[bytes, object, int, float]:
        """One datagram: ``(data, addr, recv_kernel_ns, recv_monotonic_s)``."""
        if not self.kernel:
            data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            return data, addr, time.time_ns(), time.monotonic()
        data, ancdata, _flags, addr = self.sock.recvmsg(MAX_DATAGRAM, self._ancsize)
        now_ns = time.time_ns()
        mono = time.monotonic()
        for level, kind, payload in ancdata:
            if level == socket.SOL_SOCKET and kind == _SCM_TIMESTAMPNS \
                    and len(payload) >= _TIMESPEC.size:
                sec, nsec = _TIMESPEC.unpack_from(payload)
                stamp = sec * 1_000_000_000 + nsec
                if stamp <= now_ns:
                    return data, addr, stamp, mono - (now_ns - stamp) * 1e-9
                break   # the wall clock stepped back since: the read time is the best bound
        return data, addr, now_ns, mono
