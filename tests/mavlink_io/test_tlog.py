"""The .tlog written through the frame observer reads back with pymavlink."""

from __future__ import annotations

import asyncio
import time

from pymavlink import mavutil

from companion.mavlink_io.tlog import TlogWriter
from companion.mavlink_io.vehicle import Vehicle
from .fake_px4 import FakePX4


def test_tlog_format_reads_back(tmp_path):
    from pymavlink.dialects.v20 import common as mav
    path = tmp_path / "flight.tlog"
    sender = mav.MAVLink(None, 1, 1)
    t0 = time.time()
    with TlogWriter(path) as log:
        for i in range(10):
            buf = bytes(mav.MAVLink_local_position_ned_message(i, i, 0, 0, 0, 0, 0)
                        .pack(sender))
            sender.seq += 1
            log.observe("rx", t0 + i * 0.1, buf)
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    msgs = []
    while (m := conn.recv_match()) is not None:
        msgs.append(m)
    assert [m.time_boot_ms for m in msgs] == list(range(10))
    assert abs(msgs[3]._timestamp - (t0 + 0.3)) < 1e-3


async def test_vehicle_traffic_to_tlog(tmp_path, fast_link):
    path = tmp_path / "flight.tlog"
    log = TlogWriter(path)
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", fast_link, frame_observer=log.observe)
    fake = await FakePX4.start(vehicle.transport.local_address[1])
    try:
        await vehicle.connect()
        await vehicle.next_pose(2.0)
        vehicle.send_attitude_target([1, 0, 0, 0], 0.5)
        await asyncio.sleep(0.05)
    finally:
        await vehicle.close()
        fake.close()
        log.close()
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    types = set()
    while (m := conn.recv_match()) is not None:
        types.add(m.get_type())
    assert {"HEARTBEAT", "COMMAND_LONG", "COMMAND_ACK", "LOCAL_POSITION_NED",
            "SET_ATTITUDE_TARGET"} <= types
