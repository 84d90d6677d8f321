"""MAVLink 2 signing at the stub's edge, and the lockstep clock with a client in the loop."""

from __future__ import annotations

import asyncio
import os

import pytest
from pymavlink.dialects.v20 import common as M

from sitl_stub.server import StubServer
from mavwire.errors import SigningKeyError
from mavwire.keys import load_key_file as load_signing_key
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)


def _att(thrust=0.5):
    return M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, thrust)


def test_key_files_hex_or_raw(tmp_path):
    key = os.urandom(32)
    (tmp_path / "raw").write_bytes(key)
    (tmp_path / "hex").write_text(key.hex() + "\n")
    (tmp_path / "short").write_text("abcd")
    assert load_signing_key(tmp_path / "raw") == key
    assert load_signing_key(tmp_path / "hex") == key
    with pytest.raises(SigningKeyError, match="32 raw bytes or 64 hex"):
        load_signing_key(tmp_path / "short")
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_signing_key(tmp_path / "missing")


async def test_signing_drops_unsigned_wrong_and_replayed_setpoints_and_commands():
    key = os.urandom(32)
    good, unsigned, wrong = RawClient(key=key), RawClient(), RawClient(key=os.urandom(32))
    stub = await StubServer(bind_port=0, remote=good.addr, speed=20.0, signing_key=key).start()
    try:
        for c in (good, unsigned, wrong):
            c.target = ("127.0.0.1", stub.port)
        # Outgoing frames are signed.
        await good.recv_match("HEARTBEAT")
        raw = None
        while raw is None:
            try:
                raw, _ = good.sock.recvfrom(65536)
            except BlockingIOError:
                await asyncio.sleep(0.01)
        assert raw[0] == 0xFD and raw[2] & 0x01
        unsigned.send(_att())
        unsigned.send(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        wrong.send(_att())
        wrong.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))   # signed, bad: refused too
        frame = good.send(_att())
        good.send_raw(frame)                                         # replay of the same bytes
        await asyncio.sleep(0.2)
        c = stub.counters
        assert c["unsigned"] == 2 and c["bad_signature"] == 2 and c["replayed"] == 1
        assert c["setpoints"] == 1 and not stub.armed
        # Unsigned non-critical traffic (heartbeat, timesync) is accepted, like PX4.
        unsigned.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
        await asyncio.sleep(0.1)
        assert stub.counters["unsigned"] == 2
        ack = await good.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == 0 and stub.armed
    finally:
        await stub.stop()
        for c in (good, unsigned, wrong):
            c.close()


async def test_lockstep_waits_for_one_setpoint_per_pose_and_releases_on_silence():
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=float("inf"),
                            lockstep=True).start()
    client.target = ("127.0.0.1", stub.port)
    try:
        client.send(_att())
        # Warm up: answer only the newest pose until the backlog from before the stream is gone.
        for _ in range(30):
            await asyncio.sleep(0.01)
            poses = [m for m in client.drain() if m.get_type() == "LOCAL_POSITION_NED"]
            if poses:
                client.send(_att())
        client.pending.clear()
        stamps = []
        # Answer 100 poses, each one late (5 ms wall): the simulation must not run ahead.
        while len(stamps) < 100:
            m = await client.recv_match("LOCAL_POSITION_NED")
            stamps.append(m.time_boot_ms)
            await asyncio.sleep(0.005)
            t_before = stub.time_s
            assert t_before * 1000 <= m.time_boot_ms + 1e-6    # still at the pose we answer
            client.send(_att())
        steps = {b - a for a, b in zip(stamps, stamps[1:])}
        assert steps == {20}                                  # every 50 Hz pose, none skipped
        c = stub.counters
        assert c["lockstep_timeouts"] == 0 and c["lockstep_waits"] >= 95
        # Client goes silent: one bounded wait, then the simulation runs free again.
        t0 = stub.time_s
        assert await stub.wait_until(lambda s: s.time_s > t0 + 5.0, 5.0)
        assert stub.counters["lockstep_timeouts"] == 1
    finally:
        await stub.stop()
        client.close()


async def test_lockstep_respects_the_speed_cap():
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=10.0, lockstep=True).start()
    client.target = ("127.0.0.1", stub.port)
    try:
        client.send(_att())
        loop = asyncio.get_running_loop()
        t_wall0, t_sim0 = loop.time(), stub.time_s
        while loop.time() - t_wall0 < 1.0:
            if [m for m in client.drain() if m.get_type() == "LOCAL_POSITION_NED"]:
                client.send(_att())
            await asyncio.sleep(0.002)
        advanced = stub.time_s - t_sim0
        assert 7.0 <= advanced <= 10.5            # answered every pose, paced at 10x
        assert stub.counters["lockstep_waits"] > 300
    finally:
        await stub.stop()
        client.close()
