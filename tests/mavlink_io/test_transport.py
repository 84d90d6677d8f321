"""Transport round trips over loopback UDP and TCP, and a pseudo-terminal as serial line."""

from __future__ import annotations

import asyncio
import os
import socket

import pytest
from pymavlink.dialects.v20 import common as mav

from companion.mavlink_io.errors import LinkError
from companion.mavlink_io.transport import MavlinkTransport


def hb():
    return mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)


async def until(pred, timeout=2.0):
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not pred():
        if loop.time() > end:
            raise AssertionError("condition not reached")
        await asyncio.sleep(0.01)


async def test_udp_round_trip_and_peer_learning():
    listen = await MavlinkTransport.open("udpin://127.0.0.1:0", 1, 191)
    port = listen.local_address[1]
    out = await MavlinkTransport.open(f"udpout://127.0.0.1:{port}", 1, 1)
    got_l, got_o, frames = [], [], []
    listen.set_message_handler(got_l.append)
    out.set_message_handler(got_o.append)
    listen.add_frame_observer(lambda d, t, f: frames.append((d, f)))
    try:
        assert listen.send(hb()) is False  # no peer yet
        assert listen.counters["tx_no_peer"] == 1
        assert out.send(hb())
        await until(lambda: got_l)
        assert listen.peer[1] == out.local_address[1]
        assert listen.send(mav.MAVLink_command_ack_message(400, 0, 0, 0, 1, 1))
        await until(lambda: got_o)
        assert got_o[0].get_type() == "COMMAND_ACK" and got_o[0].get_srcComponent() == 191
        assert [d for d, _ in frames] == ["rx", "tx"]
        # Garbage from a third socket does not steal the peer.
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.sendto(os.urandom(40), ("127.0.0.1", port))
        s.close()
        await asyncio.sleep(0.05)
        assert listen.peer[1] == out.local_address[1]
    finally:
        listen.close()
        out.close()
    assert listen.send(hb()) is False


async def test_tcp_round_trip():
    server = await MavlinkTransport.open("tcpin://127.0.0.1:0", 1, 1)
    port = server.local_address[1]
    client = await MavlinkTransport.open(f"tcp://127.0.0.1:{port}", 1, 191)
    got_s, got_c = [], []
    server.set_message_handler(got_s.append)
    client.set_message_handler(got_c.append)
    try:
        for _ in range(20):
            assert client.send(hb())
        await until(lambda: len(got_s) == 20)
        await until(lambda: server.peer is not None)
        assert server.send(hb())
        await until(lambda: got_c)
    finally:
        client.close()
        server.close()


async def test_serial_over_pty():
    master, slave = os.openpty()
    path = os.ttyname(slave)
    link = await MavlinkTransport.open(f"serial://{path}:115200", 1, 191)
    got = []
    link.set_message_handler(got.append)
    try:
        sender = mav.MAVLink(None, 1, 1)
        data = b"".join(bytes(hb().pack(sender)) for _ in range(5))
        os.write(master, data[:13])
        os.write(master, data[13:])
        await until(lambda: len(got) == 5)
        assert link.send(hb())
        loop = asyncio.get_running_loop()
        echoed = await loop.run_in_executor(None, os.read, master, 100)
        assert echoed[0] == 0xFD
    finally:
        link.close()
        os.close(master)
        os.close(slave)


async def test_open_errors_are_link_errors():
    with pytest.raises(LinkError, match="cannot open"):
        await MavlinkTransport.open("serial:///dev/does-not-exist:57600")
    first = await MavlinkTransport.open("udpin://127.0.0.1:0")
    try:
        with pytest.raises(LinkError):
            await MavlinkTransport.open(f"udpin://127.0.0.1:{first.local_address[1]}")
    finally:
        first.close()


async def test_handler_exception_does_not_escape():
    listen = await MavlinkTransport.open("udpin://127.0.0.1:0")
    out = await MavlinkTransport.open(f"udpout://127.0.0.1:{listen.local_address[1]}")

    def boom(_msg):
        raise RuntimeError("bug")

    listen.set_message_handler(boom)
    try:
        out.send(hb())
        await until(lambda: listen.counters["handler_errors"] == 1)
    finally:
        listen.close()
        out.close()


async def test_udp_messages_carry_the_kernel_receive_time():
    """Each message comes with the time its datagram reached the socket (SO_TIMESTAMPNS):
    never later than its decode, and before it when the loop was busy meanwhile."""
    import time

    listen = await MavlinkTransport.open("udpin://127.0.0.1:0", 1, 191)
    got, plain, tlog = [], [], []

    def timed(msg, kernel_ns, mono_s):
        got.append((msg.get_type(), kernel_ns, mono_s, time.time_ns(), time.monotonic()))

    listen.set_timed_message_handler(timed)
    listen.set_message_handler(plain.append)          # the existing callback still works
    listen.add_frame_observer(lambda d, t, f: tlog.append((d, t)))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender = mav.MAVLink(None, 1, 1)
    try:
        assert listen._reader is not None and listen._reader.kernel   # Linux: kernel stamps on
        sent_ns = time.time_ns()
        tx.sendto(hb().pack(sender), listen.local_address)
        time.sleep(0.05)          # the event loop is busy: the datagram waits in the socket
        await until(lambda: got)
        name, kernel_ns, mono_s, decoded_ns, decoded_mono = got[0]
        assert name == "HEARTBEAT" and len(plain) == 1
        assert sent_ns <= kernel_ns <= decoded_ns and mono_s <= decoded_mono
        assert decoded_ns - kernel_ns >= 40_000_000          # the 50 ms it waited, not 0
        assert decoded_mono - mono_s == pytest.approx((decoded_ns - kernel_ns) * 1e-9, abs=0.01)
        assert tlog == [("rx", pytest.approx(kernel_ns * 1e-9, abs=1e-6))]   # .tlog: arrival
        for i in range(200):
            tx.sendto(hb().pack(sender), listen.local_address)
        await until(lambda: len(got) == 201)
        assert all(k <= d and m <= dm for _, k, m, d, dm in got)
    finally:
        tx.close()
        listen.close()


async def test_wanted_ids_skip_decoding_but_are_still_checked_and_logged():
    listen = await MavlinkTransport.open("udpin://127.0.0.1:0", 1, 191)
    listen.codec.wanted = frozenset({mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED})
    got, tlog = [], []
    listen.set_message_handler(got.append)
    listen.add_frame_observer(lambda d, t, f: tlog.append(f))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender = mav.MAVLink(None, 1, 1)
    try:
        pose = mav.MAVLink_local_position_ned_message(5, 1, 2, 3, 0, 0, 0).pack(sender)
        beat = hb().pack(sender)
        bad = bytearray(hb().pack(sender))
        bad[-1] ^= 0xFF                                   # CRC broken
        tx.sendto(beat + pose + bytes(bad), listen.local_address)
        await until(lambda: got)
        await asyncio.sleep(0.02)
        assert [m.get_type() for m in got] == ["LOCAL_POSITION_NED"]
        assert tlog == [beat, pose]                      # both valid frames logged, in order
        assert listen.codec.rx_unread == 1 and listen.dropped["bad_crc"] == 1
    finally:
        tx.close()
        listen.close()
