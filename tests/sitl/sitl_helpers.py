"""Shared helpers of the SITL-stub tests: a raw pymavlink UDP client on a free port."""

from __future__ import annotations

import asyncio
import socket
import time

from pymavlink.dialects.v20 import common as M

from mavwire.signing import signing_timestamp_now


def free_udp_port() -> int:
    """A UDP port that was free a moment ago (for clients that must bind by number)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class RawClient:
    """A GCS-like pymavlink client bound to an ephemeral loopback port."""

    def __init__(self, sysid: int = 255, compid: int = 190, key: bytes | None = None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.mav = M.MAVLink(None, sysid, compid)
        if key is not None:
            self.mav.signing.secret_key = bytes(key)
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = signing_timestamp_now()
        self.parser = M.MAVLink(None)
        self.parser.robust_parsing = True
        self.target = None
        self.received: list = []
        self.pending: list = []

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    @property
    def addr(self):
        return ("127.0.0.1", self.port)

    def send(self, msg) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        self.sock.sendto(buf, self.target)
        return buf

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.target)

    def drain(self) -> list:
        out = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65536)
            except BlockingIOError:
                break
            out.extend(m for m in (self.parser.parse_buffer(data) or [])
                       if m.get_type() != "BAD_DATA")
        self.received.extend(out)
        return out

    async def recv_match(self, mtype: str, cond=None, timeout: float = 5.0):
        """Next message of ``mtype`` (and ``cond``) not yet matched, oldest first."""
        deadline = time.monotonic() + timeout
        while True:
            self.pending.extend(self.drain())
            del self.pending[:-20000]
            for i, m in enumerate(self.pending):
                if m.get_type() == mtype and (cond is None or cond(m)):
                    del self.pending[: i + 1]
                    return m
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {mtype} within {timeout} s")
            await asyncio.sleep(0.001)

    async def command(self, command: int, *params, target=(1, 1), timeout: float = 3.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.pending.extend(self.drain())
        self.pending = [m for m in self.pending if m.get_type() != "COMMAND_ACK"]
        self.send(M.MAVLink_command_long_message(target[0], target[1], command, 0, *p))
        return await self.recv_match("COMMAND_ACK", lambda m: m.command == command, timeout)

    def close(self) -> None:
        self.sock.close()
