"""The vehicle decodes only what it reads, and a pose's receive time is its datagram's arrival
at the socket (issue 13), not the moment the event loop got to it."""

from __future__ import annotations

import asyncio
import dataclasses
import socket
import time

import pytest
from pymavlink.dialects.v20 import common as M

from companion.config import LinkConfig
from companion.mavlink_io.mavsdk_support import LINK_READ_IDS, PoseArrivals
from companion.mavlink_io.pose import PoseAssembler, frame_source
from companion.mavlink_io.vehicle import READ_IDS, Vehicle
from sitl_stub.server import StubServer


@pytest.fixture
def link() -> LinkConfig:
    return dataclasses.replace(LinkConfig(), connect_timeout_s=5.0, command_timeout_s=0.5)


async def _vehicle_on_stub(link: LinkConfig):
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", link)
    stub = StubServer(bind_port=0, remote=("127.0.0.1", vehicle.transport.local_address[1]),
                      speed=5.0)
    await stub.start()
    await vehicle.connect()
    return vehicle, stub


@pytest.mark.timeout(60)
async def test_only_the_read_ids_are_decoded_the_rest_is_counted(link):
    vehicle, stub = await _vehicle_on_stub(link)
    try:
        # the pose ids are read from their frames (struct), not decoded by pymavlink
        assert vehicle.transport.codec.wanted == READ_IDS - {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
                                                             M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION}
        for _ in range(20):
            await vehicle.next_pose(timeout_s=2.0)
        stats = vehicle.stats()
        # the stub streams SYS_STATUS, BATTERY_STATUS, ATTITUDE, ... that nobody here reads
        assert stats["rx_unread"] > 0 and stats["poses"] >= 20
        assert vehicle.landed_state == "ON_GROUND" and vehicle.flight_mode == "AUTO.LOITER"
        # a listener that asks for an id gets it decoded; one that asks for none gets everything
        seen: list[int] = []
        vehicle.add_message_listener(lambda m: seen.append(m.get_msgId()), ids={M.MAVLINK_MSG_ID_SYS_STATUS})
        assert M.MAVLINK_MSG_ID_SYS_STATUS in vehicle.transport.codec.wanted
        assert await stub.wait_until(lambda s: M.MAVLINK_MSG_ID_SYS_STATUS in seen, 3.0)
        # a listener of a pose id: the pose ids are decoded again, each pose taken once
        vehicle.add_message_listener(lambda m: seen.append(m.get_msgId()),
                                     ids={M.MAVLINK_MSG_ID_LOCAL_POSITION_NED})
        assert READ_IDS <= vehicle.transport.codec.wanted
        before = vehicle.drop_counts().get("out_of_order", 0)
        for _ in range(10):
            await vehicle.next_pose(timeout_s=2.0)
        assert M.MAVLINK_MSG_ID_LOCAL_POSITION_NED in seen
        assert vehicle.drop_counts().get("out_of_order", 0) == before
        vehicle.add_message_listener(lambda m: None)
        assert vehicle.transport.codec.wanted is None
    finally:
        await vehicle.close()
        await stub.stop()


@pytest.mark.timeout(60)
async def test_pose_receive_time_is_the_kernel_stamp_not_the_read(link):
    vehicle, stub = await _vehicle_on_stub(link)
    try:
        await vehicle.next_pose(timeout_s=2.0)
        await stub.stop()                        # from here on only our own frames arrive
        last_ms = vehicle.pose.time_s * 1000.0
        mav = M.MAVLink(None, stub.sysid, 1)
        frames = b"".join(m.pack(mav) for m in (
            M.MAVLink_attitude_quaternion_message(int(last_ms) + 50, 1.0, 0.0, 0.0, 0.0, 0, 0, 0),
            M.MAVLink_local_position_ned_message(int(last_ms) + 60, 1.0, 2.0, -3.0, 0.0, 0.0, 0.0)))
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            sent = time.monotonic()
            s.sendto(frames, ("127.0.0.1", vehicle.transport.local_address[1]))
        time.sleep(0.08)                         # the event loop is busy: the datagram waits
        pose = await vehicle.next_pose(timeout_s=2.0)
        read = time.monotonic()
        assert pose.position_ned.tolist() == [1.0, 2.0, -3.0]
        assert sent - 0.005 <= pose.received_monotonic_s <= sent + 0.03
        assert read - pose.received_monotonic_s >= 0.075
        # link health still counts from the read: the pose is fresh for the watchdog
        assert vehicle.pose_age() < 0.05
    finally:
        await vehicle.close()
        await stub.stop()


def test_pose_arrivals_match_mavsdk_poses_by_system_and_stamp():
    arrivals = PoseArrivals(keep=3)
    arrivals.arrived(1, 1000, 5.0)
    arrivals.arrived(2, 1000, 6.0)
    assert arrivals.take(1, 1000) == 5.0
    assert arrivals.take(1, 1000) is None        # taken once
    for ms in (1020, 1040, 1060):
        arrivals.arrived(1, ms, ms / 1000.0)
    assert arrivals.take(2, 1000) is None        # the oldest fell out (keep = 3)
    assert arrivals.take(1, 1060) == 1.06
    assert {0, 83, 32} <= LINK_READ_IDS and 245 not in LINK_READ_IDS


def test_pose_frames_are_read_like_decoded_messages_including_trimmed_payloads():
    mav = M.MAVLink(None, 1, 1)
    asm_frames, asm_msgs = PoseAssembler(), PoseAssembler()
    parser = M.MAVLink(None)
    for ms, pos, q in ((1000, (1.5, -2.25, -3.0, 0.5, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
                       (1020, (1.5, -2.0, -3.0, 0.0, 0.0, 0.0), (0.7071, 0.0, 0.0, 0.7071))):
        aq = M.MAVLink_attitude_quaternion_message(ms, *q, 0, 0, 0).pack(mav)
        lpn = M.MAVLink_local_position_ned_message(ms, *pos).pack(mav)
        assert lpn[1] < 28                       # trailing zero bytes trimmed on the wire
        asm_frames.attitude_frame(aq)
        asm_msgs.attitude(parser.decode(bytearray(aq)))
        a = asm_frames.local_position_frame(lpn, 5.0)
        b = asm_msgs.local_position(parser.decode(bytearray(lpn)), 5.0)
        assert a.time_s == b.time_s and a.received_monotonic_s == 5.0
        assert a.position_ned.tolist() == b.position_ned.tolist()
        assert a.velocity_ned.tolist() == b.velocity_ned.tolist()
        assert a.q_wxyz.tolist() == b.q_wxyz.tolist()
    assert frame_source(lpn) == (M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, (1, 1))
    bad = M.MAVLink_local_position_ned_message(2000, float("nan"), 0, 0, 0, 0, 0).pack(mav)
    assert asm_frames.local_position_frame(bad, 6.0) is None
    assert asm_frames.dropped["invalid_position"] == 1


async def test_unsigned_setpoints_are_packed_as_pymavlink_would(link):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as peer:
        peer.bind(("127.0.0.1", 0))
        peer.settimeout(2.0)
        vehicle = await Vehicle.open(f"udpout://127.0.0.1:{peer.getsockname()[1]}", link)
        try:
            vehicle.autopilot = (7, 1)
            seq = vehicle.transport.codec.mav.seq
            q = (0.9961946980917455, 0.0, 0.08715574274765817, 0.0)
            assert vehicle.send_attitude_target(q, 0.55, 12.345)
            got = b""
            while not got or got[7] != M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET:  # skip heartbeats
                got = peer.recv(2048)
            ref = M.MAVLink(None, link.system_id, link.component_id)
            ref.seq = got[4]
            want = M.MAVLink_set_attitude_target_message(12345, 7, 1, 7, list(q), 0, 0, 0, 0.55).pack(ref)
            assert got == want
            assert vehicle.transport.codec.mav.seq != seq and vehicle.stats()["tx_frames"] >= 1
        finally:
            await vehicle.close()
