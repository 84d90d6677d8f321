"""A small fake PX4 autopilot for tests, written directly on pymavlink (not on mavlink_io).

It binds an ephemeral UDP port, sends to the companion's port (PX4 SITL style), sends
HEARTBEAT with PX4 custom modes, answers COMMAND_LONG with COMMAND_ACK (per-command behaviour:
accept, deny, ignore, in_progress), streams LOCAL_POSITION_NED and ATTITUDE_QUATERNION once
asked with SET_MESSAGE_INTERVAL (or when ``stream_always``), answers MAV_CMD_REQUEST_MESSAGE
for AUTOPILOT_VERSION (what MAVSDK wants), echoes PARAM_SET, and records every message.
"""

from __future__ import annotations

import asyncio
import math
import time
from typing import Any

from pymavlink.dialects.v20 import common as mav


class FakePX4(asyncio.DatagramProtocol):
    def __init__(self, companion_port: int, system_id: int = 1, key: bytes | None = None,
                 rate_hz: float = 50.0, stream_always: bool = False) -> None:
        self.mav = mav.MAVLink(None, system_id, 1)
        self.mav.robust_parsing = True
        self.key = key
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = 1
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
        self.companion = ("127.0.0.1", companion_port)
        self.rate_hz = rate_hz
        self.stream_always = stream_always
        self.behaviour: dict[int, str] = {}
        self.statustext: dict[int, str] = {}
        self.received: list[Any] = []
        self.armed = False
        self.custom_mode = (4 << 16) | (3 << 24)  # AUTO.LOITER
        self.landed_state = 1
        self.intervals: dict[int, float] = {}
        self.boot = time.monotonic()
        self.position = [0.0, 0.0, 0.0]
        self.transport: asyncio.DatagramTransport | None = None
        self.tasks: list[asyncio.Task] = []
        self.send_heartbeat = True
        self.bad_q = False

    @classmethod
    async def start(cls, companion_port: int, **kw: Any) -> "FakePX4":
        loop = asyncio.get_running_loop()
        self = cls(companion_port, **kw)
        await loop.create_datagram_endpoint(lambda: self, local_addr=("127.0.0.1", 0))
        self.tasks = [loop.create_task(self._heartbeats()), loop.create_task(self._streams())]
        return self

    @property
    def port(self) -> int:
        assert self.transport is not None
        return self.transport.get_extra_info("sockname")[1]

    def connection_made(self, transport: Any) -> None:
        self.transport = transport

    def close(self) -> None:
        for t in self.tasks:
            t.cancel()
        if self.transport is not None:
            self.transport.close()

    def time_ms(self) -> int:
        return int((time.monotonic() - self.boot) * 1000)

    def send(self, msg: Any) -> None:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        if self.transport is not None:
            self.transport.sendto(buf, self.companion)

    def send_raw(self, data: bytes) -> None:
        assert self.transport is not None
        self.transport.sendto(data, self.companion)

    async def _heartbeats(self) -> None:
        while True:
            if self.send_heartbeat:
                base = 1 | (128 if self.armed else 0)
                self.send(mav.MAVLink_heartbeat_message(2, 12, base, self.custom_mode, 4, 3))
                self.send(mav.MAVLink_extended_sys_state_message(0, self.landed_state))
            await asyncio.sleep(0.2)

    async def _streams(self) -> None:
        period = 1.0 / self.rate_hz
        while True:
            await asyncio.sleep(period)
            t = self.time_ms()
            if self.stream_always or 31 in self.intervals:
                q = [float("nan")] * 4 if self.bad_q else [1.0, 0.0, 0.0, 0.0]
                self.send(mav.MAVLink_attitude_quaternion_message(t, *q, 0, 0, 0))
            if self.stream_always or 32 in self.intervals:
                x, y, z = self.position
                self.send(mav.MAVLink_local_position_ned_message(t, x, y, z, 0.1, 0.2, -0.3))

    def datagram_received(self, data: bytes, addr: Any) -> None:
        msgs = self.mav.parse_buffer(data) or []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                continue
            self.received.append(m)
            if m.get_type() == "COMMAND_LONG":
                self._command(m)
            elif m.get_type() == "PARAM_SET":
                self.send(mav.MAVLink_param_value_message(m.param_id.encode(), m.param_value,
                                                          9, 1, 0))

    def _ack(self, m: Any, result: int) -> None:
        self.send(mav.MAVLink_command_ack_message(m.command, result, 0, 0,
                                                  m.get_srcSystem(), m.get_srcComponent()))

    def _command(self, m: Any) -> None:
        how = self.behaviour.get(m.command, "accept")
        if how == "ignore":
            return
        if m.command in self.statustext:
            self.send(mav.MAVLink_statustext_message(3, self.statustext[m.command].encode()))
        if how == "deny":
            self._ack(m, 2)
            return
        if how == "in_progress":
            self._ack(m, 5)
            asyncio.get_running_loop().call_later(0.3, self._apply_and_ack, m)
            return
        self._apply_and_ack(m)

    def _apply_and_ack(self, m: Any) -> None:
        if m.command == 400:
            self.armed = m.param1 == 1.0
        elif m.command == 176:
            self.custom_mode = (int(m.param2) << 16) | (int(m.param3) << 24)
        elif m.command == 511:
            self.intervals[int(m.param1)] = m.param2
        elif m.command == 512 and int(m.param1) == 148:
            self._ack(m, 0)
            self.send(mav.MAVLink_autopilot_version_message(
                0xFFFF, 0x01020300, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011, 1))
            return
        elif m.command == 22:
            self.custom_mode = (4 << 16) | (2 << 24)
        elif m.command == 21:
            self.custom_mode = (4 << 16) | (6 << 24)
        self._ack(m, 0)

    def commands(self, command: int) -> list[Any]:
        return [m for m in self.received if m.get_type() == "COMMAND_LONG"
                and m.command == command]

    def of_type(self, name: str) -> list[Any]:
        return [m for m in self.received if m.get_type() == name]


def isfinite_all(values: Any) -> bool:
    return all(math.isfinite(v) for v in values)
