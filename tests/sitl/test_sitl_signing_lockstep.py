"""MAVLink 2 signing at the stub's edge (also across restarts), and the lockstep clock with a
client in the loop."""

from __future__ import annotations

import asyncio
import os
import time

import pytest
from pymavlink.dialects.v20 import common as M

from mavwire.codec import MavlinkCodec
from mavwire.errors import SigningKeyError
from mavwire.keys import load_key_file
from mavwire.signing import SigningConfig, signing_timestamp_now
from sitl_stub.config import SimConfig
from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)


def _att(thrust=0.5):
    return M.MAVLink_set_attitude_target_message(0, 1, 1, 7, [1.0, 0.0, 0.0, 0.0], 0, 0, 0, thrust)


def test_key_files_hex_or_raw(tmp_path):
    key = os.urandom(32)
    (tmp_path / "raw").write_bytes(key)
    (tmp_path / "hex").write_text(key.hex() + "\n")
    (tmp_path / "short").write_text("abcd")
    assert load_key_file(tmp_path / "raw") == key
    assert load_key_file(tmp_path / "hex") == key
    with pytest.raises(SigningKeyError, match="32 raw bytes or 64 hex"):
        load_key_file(tmp_path / "short")
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_key_file(tmp_path / "missing")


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
    # The client shares the stub's process: a full GC pass of the test process on a loaded
    # machine can stall both for more than the default 0.1 s wait; the rule tested does not
    # depend on the bound.
    stub = await StubServer(SimConfig(lockstep_timeout_s=0.5), bind_port=0, remote=client.addr,
                            speed=float("inf"), lockstep=True).start()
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
        # Never faster than the cap (10 s of sim in 1 s of wall, + one tick of slack); the lower
        # bound only asks for progress: a loaded machine answers fewer poses per wall second
        # (the speed achieved is a benchmark figure, `sitl-stub --bench`, not a test).
        assert 1.0 <= advanced <= 10.5
        assert stub.counters["lockstep_waits"] > 50
    finally:
        await stub.stop()
        client.close()


# ------------------------------------------------------------------ signing across restarts
@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "stub.key"
    path.write_text(os.urandom(32).hex() + "\n")
    os.chmod(path, 0o600)
    return path


async def _recv_datagram(client: RawClient, timeout: float = 2.0) -> bytes:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            data, _ = client.sock.recvfrom(65536)
            return data
        except BlockingIOError:
            await asyncio.sleep(0.005)
    raise AssertionError("no datagram from the stub")


async def test_signed_commands_captured_before_a_stub_restart_are_refused_after(key_file):
    key = load_key_file(key_file)
    client = RawClient(key=key)
    stub = await StubServer(bind_port=0, remote=client.addr, speed=20.0,
                            signing_key=str(key_file)).start()
    captured = []
    try:
        client.target = ("127.0.0.1", stub.port)
        for _ in range(10):
            captured.append(client.send(_att()))
        captured.append(client.send(M.MAVLink_command_long_message(
            1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)))
        assert await stub.wait_until(lambda s: s.counters["commands"] >= 1, 5.0)
        assert stub.counters["setpoints"] == 10
    finally:
        await stub.stop()
    assert key_file.with_name("stub.key.state").exists()
    restarted = await StubServer(bind_port=0, remote=client.addr, speed=20.0,
                                 signing_key=str(key_file)).start()
    try:
        client.target = ("127.0.0.1", restarted.port)
        for frame in captured:
            client.send_raw(frame)
        assert await restarted.wait_until(lambda s: s.counters["replayed"] == len(captured), 5.0)
        c = restarted.counters
        assert c["setpoints"] == 0 and c["commands"] == 0 and not restarted.armed
        # the genuine client goes on (its stamps are newer): accepted at once
        client.send(_att())
        assert await restarted.wait_until(lambda s: s.counters["setpoints"] == 1, 5.0)
    finally:
        await restarted.stop()
        client.close()


async def test_a_stub_that_ran_for_minutes_stamps_at_the_clock(key_file):
    """Its clock jumps 3 minutes (a long run, faked): its stamps follow, so a companion started
    now takes its frames at once (the old '+1 per frame' counter fell behind the clock)."""
    offset = [0.0]

    def clock() -> float:
        return time.time() + offset[0]

    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=5.0,
                            signing_key=str(key_file), signing_clock=clock).start()
    try:
        await _recv_datagram(client)
        offset[0] = 180.0
        floor = signing_timestamp_now(clock())
        await asyncio.sleep(0.05)
        while True:   # skip what was queued before the jump
            data = await _recv_datagram(client)
            if int.from_bytes(data[-12:-6], "little") >= floor:
                break
        companion = MavlinkCodec(245, 191, SigningConfig(load_key_file(key_file), persist=False),
                                 signing_clock=clock)
        later = await _recv_datagram(client)
        got = companion.feed(later)
        assert got and not companion.dropped, companion.dropped
        for _msg, frame in got:
            assert int.from_bytes(frame[-12:-6], "little") >= floor
    finally:
        await stub.stop()
        client.close()
