"""The fleet message: round trip, and refusal of malformed input at the edge."""

import struct

import numpy as np
import pytest

from companion.fleet.messages import FleetMessage, FleetMessageError, decode, encode


def _msg(**kw):
    base = dict(vehicle_id=3, seq=17, map_version=2, time_s=12.5, position_ned=(1.0, -2.0, -3.0),
                first_segment=40, segments=np.array([[[0.0, 0.0], [0.5, 0.25]], [[0.5, 0.25], [1.0, 0.5]]]),
                plan=np.array([[2.0, 3.0], [4.0, 5.0]]), claims=((4, 0.25), (1, 0.125)), acks=((1, 10), (2, 7)),
                flags=1)
    base.update(kw)
    return FleetMessage(**base)


def test_round_trip_keeps_every_field():
    m = decode(encode(_msg()))
    assert (m.vehicle_id, m.seq, m.map_version, m.time_s, m.first_segment, m.flags) == (3, 17, 2, 12.5, 40, 1)
    assert m.position_ned == (1.0, -2.0, -3.0)
    np.testing.assert_allclose(m.segments, [[[0, 0], [0.5, 0.25]], [[0.5, 0.25], [1.0, 0.5]]])
    np.testing.assert_allclose(m.plan, [[2, 3], [4, 5]])
    assert m.claims == ((4, 0.25), (1, 0.125)) and m.acks == ((1, 10), (2, 7))


def test_compact_size():
    # 44-byte header, 16 bytes a segment, 8 a plan point, 6 a claim and a ack
    assert len(encode(_msg())) == 44 + 2 * 16 + 2 * 8 + 2 * 6 + 2 * 6


def test_nan_never_reaches_the_wire():
    with pytest.raises(FleetMessageError, match="position"):
        encode(_msg(position_ned=(float("nan"), 0.0, 0.0)))
    with pytest.raises(FleetMessageError, match="segment"):
        encode(_msg(segments=np.array([[[0.0, np.inf], [0.0, 0.0]]])))


@pytest.mark.parametrize("mutate, match", [
    (lambda b: b"XYZ" + b[3:], "magic"),
    (lambda b: b[:3] + bytes([9]) + b[4:], "version"),
    (lambda b: b[:-1], "bytes"),
    (lambda b: b + b"\0", "bytes"),
    (lambda b: b[:10], "shorter"),
])
def test_malformed_bytes_are_refused(mutate, match):
    with pytest.raises(FleetMessageError, match=match):
        decode(mutate(encode(_msg())))


def test_nan_inside_the_bytes_is_refused():
    raw = bytearray(encode(_msg()))
    struct.pack_into("<f", raw, 44, float("nan"))  # the first segment's first number
    with pytest.raises(FleetMessageError, match="not finite"):
        decode(bytes(raw))


def test_double_claim_and_bad_ids_are_refused():
    with pytest.raises(FleetMessageError, match="claimed twice"):
        encode(_msg(claims=((1, 0.5), (1, 0.25))))
    with pytest.raises(FleetMessageError, match="vehicle id"):
        encode(_msg(vehicle_id=0))
    with pytest.raises(FleetMessageError, match="bid"):
        encode(_msg(claims=((1, -1.0),)))
