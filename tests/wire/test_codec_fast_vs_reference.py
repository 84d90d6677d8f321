"""The codec's fast path (ids nobody reads: checked, not decoded) against the reference path
(every frame decoded by pymavlink), on random datagrams with random corruption: the same
frames accepted, the same refusals counted."""

from __future__ import annotations

import collections

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from mavwire.codec import MavlinkCodec


def _messages(rng):
    f = lambda: float(rng.normal())
    return [M.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3),
            M.MAVLink_local_position_ned_message(int(rng.integers(0, 2**31)), f(), f(), f(), f(), f(), f()),
            M.MAVLink_attitude_quaternion_message(int(rng.integers(0, 2**31)), f(), f(), f(), f(), f(), f(), f()),
            M.MAVLink_highres_imu_message(7, *[f() for _ in range(13)], 0),
            M.MAVLink_attitude_target_message(9, 7, [f(), f(), f(), f()], f(), f(), f(), abs(f())),
            M.MAVLink_statustext_message(6, b"text %d" % int(rng.integers(0, 99))),
            M.MAVLink_sys_status_message(0, 0, 0, 500, 11000, -1, 90, 0, 0, 0, 0, 0, 0)]


def _datagrams(seed: int, count: int = 300):
    rng = np.random.default_rng(seed)
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    for _ in range(count):
        msgs = _messages(rng)
        frames = [bytes(msgs[int(k)].pack(mav)) for k in rng.integers(0, len(msgs), size=int(rng.integers(1, 5)))]
        data = bytearray(b"".join(frames))
        for _ in range(int(rng.integers(0, 3))):          # flips, cuts and junk
            kind = rng.integers(0, 4)
            if kind == 0 and data:
                data[int(rng.integers(0, len(data)))] ^= 1 << int(rng.integers(0, 8))
            elif kind == 1 and len(data) > 2:
                del data[int(rng.integers(1, len(data))):]
            elif kind == 2:
                data[0:0] = bytes(rng.integers(0, 256, size=int(rng.integers(1, 6)), dtype=np.uint8))
        yield bytes(data)


@pytest.mark.parametrize("seed", range(6))
def test_fast_path_accepts_and_refuses_as_the_reference(seed):
    wanted = frozenset({0, 253})     # HEARTBEAT and STATUSTEXT decoded, the rest checked only
    fast, ref = MavlinkCodec(200, 191, wanted=wanted), MavlinkCodec(200, 191)
    got, expected = collections.Counter(), collections.Counter()
    for data in _datagrams(seed):
        items = fast.feed(data)
        got.update(f for _, f in items)
        got.update(fast.unread)
        for msg, f in items:
            assert msg.get_msgId() in wanted
        expected.update(f for _, f in ref.feed(data))
    assert got == expected and sum(got.values()) > 300
    assert fast.dropped == ref.dropped
    assert fast.rx_frames + fast.rx_unread == ref.rx_frames


def test_a_whole_datagram_frame_is_not_copied():
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    data = bytes(M.MAVLink_local_position_ned_message(1, 0, 0, 0, 0, 0, 0).pack(mav))
    codec = MavlinkCodec(200, 191, wanted=frozenset({0}))
    codec.feed(data)
    assert codec.unread == [data] and codec.unread[0] is data
