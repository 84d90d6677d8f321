"""Random and mutated datagrams never crash the stub; every refused frame is counted."""

from __future__ import annotations

import asyncio
import random

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.inbound import Inbound
from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)


def _valid_frames(mav):
    yield M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5).pack(mav)
    yield M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav)
    yield M.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, 1, 0b110111111000, 1.0, 2.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav)
    yield M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav)
    yield M.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1).pack(mav)


def test_inbound_survives_mutations():
    rng = random.Random(5)
    inbound = Inbound(1)
    mav = M.MAVLink(None, 255, 190)
    frames = list(_valid_frames(mav))
    seen = 0
    for i in range(5000):
        buf = bytearray(rng.choice(frames))
        for _ in range(rng.randint(1, 4)):
            if not buf:
                break
            op = rng.random()
            if op < 0.5:
                buf[rng.randrange(len(buf))] = rng.randrange(256)
            elif op < 0.7:
                del buf[rng.randrange(len(buf)):]
            elif op < 0.9:
                buf += bytes(rng.randrange(256) for _ in range(rng.randint(1, 20)))
            else:
                buf = bytearray(rng.randbytes(rng.randint(0, 300)))
        for msg in inbound.frames(bytes(buf)):
            seen += 1
            if msg.get_msgId() in (82, 84, 86):
                inbound.setpoint_from(msg, 0.5, lambda a, b: (0.0, 0.0), 488.0)
    c = inbound.counters
    assert c["malformed"] > 1000
    assert c["accepted"] == seen


async def test_server_keeps_running_under_garbage():
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=50.0).start()
    client.target = ("127.0.0.1", stub.port)
    rng = random.Random(7)
    try:
        frames = list(_valid_frames(client.mav))
        for i in range(2000):
            buf = bytearray(rng.choice(frames))
            buf[rng.randrange(len(buf))] ^= 1 << rng.randrange(8)
            client.send_raw(bytes(buf))
            if i % 100 == 0:
                await asyncio.sleep(0.001)
        await asyncio.sleep(0.2)
        assert stub.error is None and stub.last_handler_error is None
        assert not stub.finished
        c = stub.counters
        assert c["malformed"] + c["unknown_message"] + c["foreign_target"] > 500
        hb = await client.recv_match("HEARTBEAT", timeout=5)
        assert hb.autopilot == M.MAV_AUTOPILOT_PX4
    finally:
        await stub.stop()
        client.close()
