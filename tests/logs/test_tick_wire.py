"""The MCAP log's per-tick messages written a chunk at a time (``tick_wire``): the same
messages as the Foxglove SDK's own encoder, batches of ticks that read back exactly, and
schemas that describe them (decoded by a generic protobuf wire reader)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from foxglove import messages as fm

from companion.follower.attitude import quaternion_from_euler
from companion.logs.columns import ROW_WIDTH, TICK_COLUMNS
from companion.logs.tick_wire import (SETPOINT, TRACKING_ERROR, decode_ticks, encode_ticks, pose_messages,
                                      quaternions_from_euler, ticks_descriptor, varint)
from testkit.protobuf_wire import fields


def _sdk_pose(ns: int, p, q) -> bytes:
    return fm.PoseInFrame(timestamp=fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000), frame_id="ned",
                          pose=fm.Pose(position=fm.Vector3(x=p[0], y=p[1], z=p[2]),
                                       orientation=fm.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3]))).encode()


def test_pose_bytes_are_the_sdks_for_every_timestamp_length():
    rng = np.random.default_rng(5)
    ns = [1, 127, 128, 999_999_999, 1_000_000_000, 1_020_000_000, 59_999_000_001, 3_600 * 10**9 + 4_000_000,
          2**31 * 10**9 + 999_999_999] + rng.integers(0, 10**13, 200).tolist()
    p, q = rng.normal(size=(len(ns), 3)) * 100, rng.normal(size=(len(ns), 4))
    got = pose_messages(ns, p, q)
    assert len(got) == len(ns)
    for t, pk, qk, b in zip(ns, p.tolist(), q.tolist(), got):
        assert b == _sdk_pose(t, pk, qk), t


def test_pose_with_zeros_decodes_to_the_same_values():
    """The SDK leaves zeros out; written here, they decode the same (proto3 defaults)."""
    b = pose_messages([0, 2_000_000_000], np.zeros((2, 3)), np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]]))
    assert fields(b[0])[2] == [b"ned"] and 1 in fields(b[0])  # an empty timestamp is still there
    assert fields(fields(b[1])[1][0]) == {1: [2]}
    pose = fields(fields(b[1])[3][0])
    q = fields(pose[2][0])
    assert [np.frombuffer(q[k][0], "<f8")[0] for k in (1, 2, 3, 4)] == [0.0, 0.0, 0.0, 1.0]


def test_ticks_batch_reads_back_every_column_bit_for_bit():
    rng = np.random.default_rng(7)
    rows = rng.normal(size=(37, ROW_WIDTH)) * 10.0 ** rng.integers(-300, 300, size=(37, ROW_WIDTH))
    rows[3, 5] = np.nan
    cols = decode_ticks(encode_ticks(rows))
    a = 0
    for name, w in TICK_COLUMNS.items():
        want = rows[:, a] if w == 1 else rows[:, a:a + w]
        np.testing.assert_array_equal(cols[name], want, err_msg=name)
        a += w
    with pytest.raises(ValueError, match="companion.Ticks"):
        decode_ticks(b"\x0a\x09" + b"\x00" * 5)  # truncated


@pytest.mark.parametrize("message", [SETPOINT, TRACKING_ERROR], ids=lambda m: m.name)
def test_fixed_messages_round_trip_and_read_the_sdks_way(message):
    rng = np.random.default_rng(9)
    n = 20
    cols = {f: rng.normal(size=(n, w)) if w > 1 else rng.normal(size=n) for f, w in message.fields}
    cols[message.fields[0][0]][0] = 0.0
    msgs = message.encode(cols)
    assert len(msgs) == n and len({len(m) for m in msgs}) == 1
    for k, m in enumerate(msgs):
        got = message.decode(m)
        for f, w in message.fields:
            assert got[f] == (cols[f][k].tolist() if w > 1 else float(cols[f][k]))
        # a generic reader sees field numbers 1.. in order: doubles, or packed doubles
        raw = fields(m)
        assert sorted(raw) == list(range(1, len(message.fields) + 1))
    # the canonical encoding (zeros left out, another order) decodes as well
    number = [n for n, (_f, w) in enumerate(message.fields, start=1) if w == 1][-1]
    decoded = message.decode(varint(number << 3 | 1) + np.float64(1.5).tobytes())
    assert decoded[message.fields[number - 1][0]] == 1.5 and decoded[message.fields[0][0]] == 0.0


def _descriptor_fields(data: bytes) -> list[tuple[str, int, int, int]]:
    file = fields(fields(data)[1][0])
    assert file[2] == [b"companion"] and file[12] == [b"proto3"]
    msg = fields(file[4][0])
    return [(f[1][0].decode(), f[3][0], f[4][0], f[5][0]) for f in map(fields, msg[2])]


def test_schemas_name_every_field_as_double():
    assert _descriptor_fields(ticks_descriptor()) == [(k, n, 3, 1) for n, k in enumerate(TICK_COLUMNS, start=1)]
    assert _descriptor_fields(SETPOINT.schema_data()) == [
        ("roll", 1, 1, 1), ("pitch", 2, 1, 1), ("yaw", 3, 1, 1), ("thrust", 4, 1, 1), ("hover_thrust", 5, 1, 1),
        ("u_des", 6, 3, 1)]


def test_quaternions_as_the_scalar_eq_3_39():
    rng = np.random.default_rng(2)
    rpy = rng.uniform(-math.pi, math.pi, size=(100, 3))
    ref = np.array([quaternion_from_euler(*r) for r in rpy.tolist()])
    np.testing.assert_allclose(quaternions_from_euler(rpy), ref, atol=1e-15)


def test_every_rows_fires_where_the_per_tick_check_does():
    """The writer finds a chunk's /tf, footprint and score rows at once (``_Every.rows``): the
    same rows as asking every tick in turn, across chunks."""
    from companion.logs.mcap import _Every

    rng = np.random.default_rng(4)
    times = np.cumsum(rng.uniform(0.001, 0.05, 3000))
    times[1000:1010] = times[999]  # repeated times
    times[2000:] -= 30.0  # the vehicle's clock went back
    for period in (0.0, 0.02, 0.2, 1.0):
        per_tick, batched = _Every(period), _Every(period)
        want = [k for k, t in enumerate(times.tolist()) if per_tick(t)]
        got = []
        for a in range(0, len(times), 37):
            got += [a + k for k in batched.rows(times[a:a + 37])]
        assert got == want, period
