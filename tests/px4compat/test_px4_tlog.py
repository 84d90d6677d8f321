"""The stub's own ``.tlog``: stamped in simulated time, monotonic, readable by mavutil."""

from __future__ import annotations

import asyncio
import math
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as M

from sitl_stub.cli import main
from sitl_stub.server import StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(60)


async def test_tlog_stamps_follow_simulated_time_at_40x(tmp_path):
    path = tmp_path / "stub.tlog"
    client = RawClient()
    stub = await StubServer(bind_port=0, remote=client.addr, speed=40.0, tlog_path=path).start()
    client.target = ("127.0.0.1", stub.port)
    try:
        client.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
        assert (await client.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)).result == 0
        assert (await client.command(M.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7)).result == 0
        wall0 = time.monotonic()
        await stub.wait_until(lambda s: s.time_s > 10.0, 10)
        wall = time.monotonic() - wall0
    finally:
        await stub.stop()
        client.close()
    log = mavutil.mavlink_connection(str(path))
    stamps, boot_ms, types = [], [], set()
    while (m := log.recv_match()) is not None:
        if m.get_type() == "BAD_DATA":
            continue
        types.add(m.get_type())
        stamps.append(m._timestamp)
        if m.get_type() == "LOCAL_POSITION_NED":
            boot_ms.append((m._timestamp, m.time_boot_ms))
    assert {"HEARTBEAT", "LOCAL_POSITION_NED", "COMMAND_LONG", "COMMAND_ACK"} <= types
    assert all(b >= a for a, b in zip(stamps, stamps[1:]))          # monotonic
    span = stamps[-1] - stamps[0]
    assert span >= 9.5 and wall < span / 5                      # sim time, not wall time
    t0, ms0 = boot_ms[0]
    for t, ms in boot_ms:                   # each stamp is the message's own sim time
        assert (t - t0) == pytest.approx((ms - ms0) / 1000.0, abs=0.002)


def test_unwritable_tlog_is_exit_2(tmp_path, capsys):
    code = main(["--tlog", str(tmp_path / "no" / "such" / "dir.tlog"), "--duration", "0.1"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tlog" in err[0]
