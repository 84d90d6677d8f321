"""The stub's UDP socket, both ways, outside the event loop's transport (issue 13).

``Outbox`` bundles outgoing frames into datagrams of up to ~1.4 kB, as PX4's UDP link does, and
sends each bundle with one ``sendto`` when the server flushes (once per pose: a client wakes
once per pose, not once per event). ``SocketReader`` reads the datagrams waiting on the same
socket without an event-loop pass (``read_pending``, non-blocking) and waits for one with a
wall-time bound (``wait_readable``): the lockstep exchange of a stub that is its event loop's
only task (``sitl-stub``) costs one ``poll`` and one ``recvfrom`` instead of a future, a timer
and a loop iteration. The event loop's datagram transport reads the same socket and then
finds it empty, which it handles as usual.
"""

from __future__ import annotations

import select

__all__ = ["Outbox", "SocketReader", "DATAGRAM_BYTES"]

DATAGRAM_BYTES = 1400


class Outbox:
    """Frames queued for the current remote; ``tlog.write(frame, t)`` records each if set."""

    def __init__(self, sim_time, tlog=None):
        self.sock = None
        self.tlog = tlog
        self.tx_errors = 0
        self._sim_time = sim_time          # () -> simulation seconds, the tlog's stamps
        self._frames: list = []
        self._size = 0

    def queue(self, frame: bytes, remote) -> None:
        """Queue ``frame``; a bundle past ``DATAGRAM_BYTES`` leaves at once."""
        self._frames.append(frame)
        self._size += len(frame)
        if self.tlog is not None:
            self.tlog.write(frame, self._sim_time())
        if self._size > DATAGRAM_BYTES:
            self.flush(remote)

    def flush(self, remote) -> None:
        """Send the queued frames as one datagram to ``remote`` (dropped without one)."""
        if not self._frames:
            return
        data = b"".join(self._frames)
        self._frames.clear()
        self._size = 0
        if remote is None or self.sock is None:
            return
        try:
            self.sock.sendto(data, remote)
        except OSError:
            self.tx_errors += 1


class SocketReader:
    """Reads ``sock`` (non-blocking) directly, handing each datagram to ``handle(data, addr)``."""

    def __init__(self, sock, handle):
        self.sock = sock
        self._handle = handle
        self._poll = select.poll()
        self._poll.register(sock, select.POLLIN)
        self.errors = 0

    def read_pending(self) -> int:
        """Handle every datagram waiting now; how many there were."""
        n = 0
        recv = self.sock.recvfrom
        while True:
            try:
                data, addr = recv(65536)
            except (BlockingIOError, InterruptedError):
                return n
            except OSError:       # e.g. ICMP port unreachable of an earlier send
                self.errors += 1
                return n
            n += 1
            self._handle(data, addr)

    def wait_readable(self, timeout_s: float) -> bool:
        """Block (at most ``timeout_s`` of wall time) until a datagram is waiting."""
        return bool(self._poll.poll(max(0.0, timeout_s) * 1000.0))
