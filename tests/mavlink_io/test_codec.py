"""Parser robustness: random bytes, truncated, oversized, corrupted frames never raise."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings, strategies as st
from pymavlink.dialects.v20 import common as mav

from companion.mavlink_io.codec import MavlinkCodec

SENDER = mav.MAVLink(None, 1, 1)


def frame(msg) -> bytes:
    buf = msg.pack(SENDER)
    SENDER.seq = (SENDER.seq + 1) % 256
    return bytes(buf)


def lpn(t=1000) -> bytes:
    return frame(mav.MAVLink_local_position_ned_message(t, 1.0, 2.0, 3.0, 0.1, 0.2, 0.3))


def test_good_frames_decode_in_one_datagram():
    codec = MavlinkCodec(1, 191)
    data = lpn(1) + frame(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)) + lpn(2)
    out = codec.feed(data)
    assert [m.get_type() for m, _ in out] == ["LOCAL_POSITION_NED", "HEARTBEAT",
                                              "LOCAL_POSITION_NED"]
    assert out[0][1] == data[: len(out[0][1])]
    assert not codec.dropped


def test_truncated_frame_is_counted():
    codec = MavlinkCodec(1, 191)
    good = lpn()
    assert codec.feed(good[:-5]) == []
    assert codec.dropped["truncated"] >= 1
    assert len(codec.feed(good)) == 1  # the next datagram is fine


def test_oversized_frame_is_counted():
    codec = MavlinkCodec(1, 191)
    # HEARTBEAT (9-byte payload) claiming a 200-byte payload.
    hb = bytearray(frame(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)))
    body = bytes(hb[:1]) + bytes([200]) + bytes(hb[2:10]) + bytes(200) + b"\x00\x00"
    assert codec.feed(body) == []
    assert codec.dropped["oversized"] == 1


def test_bad_crc_and_bad_flags_and_unknown_id():
    codec = MavlinkCodec(1, 191)
    bad = bytearray(lpn())
    bad[15] ^= 0xFF
    assert codec.feed(bytes(bad)) == []
    assert codec.dropped["bad_crc"] == 1
    flags = bytearray(lpn())
    flags[2] = 0x80
    assert codec.feed(bytes(flags)) == []
    assert codec.dropped["bad_header"] >= 1
    unknown = bytearray(lpn())
    unknown[7:10] = bytes([0xEE, 0xEE, 0x0E])
    assert codec.feed(bytes(unknown)) == []
    assert codec.dropped["unknown_message"] == 1


def test_stream_resynchronises_after_garbage_and_corruption():
    codec = MavlinkCodec(1, 191)
    rng = random.Random(7)
    good = [lpn(i) for i in range(1, 40)]
    stream = bytearray()
    for i, g in enumerate(good):
        stream += bytes(rng.randrange(256) for _ in range(rng.randrange(0, 30)))
        g = bytearray(g)
        if i % 5 == 4:
            g[12] ^= 0x55  # corrupted frame: must be dropped, not its neighbours
        stream += g
    got = []
    for i in range(0, len(stream), 17):  # arbitrary chunking, as TCP/serial would
        got += codec.feed(bytes(stream[i:i + 17]), datagram=False)
    times = [m.time_boot_ms for m, _ in got if m.get_type() == "LOCAL_POSITION_NED"]
    expected = [i + 1 for i in range(len(good)) if i % 5 != 4]
    assert set(expected) <= set(times)
    assert set(times) <= set(range(1, 40))
    assert codec.dropped["bad_crc"] + codec.dropped["garbage"] > 0


def test_100k_random_and_mutated_datagrams_never_raise():
    codec = MavlinkCodec(1, 191)
    rng = random.Random(12345)
    seeds = [lpn(5), frame(mav.MAVLink_command_ack_message(400, 0, 0, 0, 1, 191)),
             frame(mav.MAVLink_statustext_message(3, b"hello"))]
    for i in range(100_000):
        r = i % 4
        if r == 0:
            data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 64)))
        else:
            data = bytearray(rng.choice(seeds))
            for _ in range(rng.randrange(1, 4)):
                data[rng.randrange(len(data))] = rng.randrange(256)
            if r == 3:
                data = data[: rng.randrange(1, len(data) + 1)]
            data = bytes(data)
        codec.feed(data, datagram=(i % 2 == 0))
    assert sum(codec.dropped.values()) > 50_000


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=600), st.booleans())
def test_any_bytes_never_raise(data, datagram):
    codec = MavlinkCodec(1, 191)
    for m, f in codec.feed(data, datagram=datagram):
        assert f in data or not datagram


def test_encode_sequence_and_ids():
    codec = MavlinkCodec(7, 191)
    a = codec.encode(mav.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
    b = codec.encode(mav.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
    assert a[0] == 0xFD and a[5] == 7 and a[6] == 191
    assert (b[4] - a[4]) % 256 == 1
    with pytest.raises(ValueError):
        MavlinkCodec(0, 191)
