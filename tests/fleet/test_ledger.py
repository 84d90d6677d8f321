"""FleetCoverage: the others' segments are merged exactly once, whatever the delivery order."""

import itertools

import numpy as np

from companion.fleet.ledger import FleetCoverage
from companion.fleet.messages import FleetMessage


def _sender_segments(n):
    xs = np.linspace(0.0, 0.5 * n, n + 1)
    return np.stack([np.stack([xs[:-1], np.zeros(n)], -1), np.stack([xs[1:], np.zeros(n)], -1)], 1)


def _messages(vid, segs, chunk, version=0):
    return [FleetMessage(vid, k + 1, version, float(k), (0.0, 0.0, -1.0), first_segment=s,
                         segments=segs[s : s + chunk]) for k, s in enumerate(range(0, len(segs), chunk))]


def test_duplicates_and_reordering_merge_each_segment_once():
    segs = _sender_segments(20)
    msgs = _messages(2, segs, 4)
    rng = np.random.default_rng(1)
    delivered = msgs + msgs[::2] + [msgs[1]]  # duplicates
    rng.shuffle(delivered)
    got = []
    cov = FleetCoverage(1, lambda p, q: got.append((tuple(p), tuple(q))))
    for m in delivered:
        cov.receive(m)
    assert sorted(got) == sorted((tuple(p), tuple(q)) for p, q in segs)
    assert cov.held(2) == 20 and cov.acks() == ((2, 20),)
    assert cov.duplicates == 4 * (len(msgs[::2]) + 1)


def test_a_lost_message_leaves_a_gap_in_the_ack_until_resent():
    segs = _sender_segments(12)
    msgs = _messages(2, segs, 4)
    got = []
    cov = FleetCoverage(1, lambda p, q: got.append(p))
    cov.receive(msgs[0])
    cov.receive(msgs[2])
    assert cov.held(2) == 4 and len(got) == 8  # segments 8..11 merged, the ack waits for 4..7
    cov.receive(msgs[1])
    assert cov.held(2) == 12 and len(got) == 12


def test_own_messages_and_other_map_versions():
    got = []
    cov = FleetCoverage(1, lambda p, q: got.append(p), map_version=3)
    segs = _sender_segments(4)
    assert cov.receive(_messages(1, segs, 4, version=3)[0]) == 0  # its own
    cov.receive(_messages(2, segs, 4, version=2)[0])  # older: dropped, but held (not asked again)
    assert got == [] and cov.dropped_stale == 4 and cov.held(2) == 4
    cov.receive(_messages(3, segs, 4, version=4)[0])  # newer: deferred, not acked
    assert got == [] and cov.deferred_newer == 4 and cov.held(3) == 0
    cov.set_map_version(4)
    cov.receive(_messages(3, segs, 4, version=4)[0])
    assert len(got) == 4 and cov.held(3) == 4


def test_segments_outside_the_map_are_refused():
    got = []
    cov = FleetCoverage(1, lambda p, q: got.append(p), bounds=(-10, 10, -10, 10), margin_m=5.0)
    far = np.array([[[0.0, 0.0], [100.0, 0.0]]])
    cov.receive(FleetMessage(2, 1, 0, 0.0, (0.0, 0.0, -1.0), segments=far))
    assert got == [] and cov.refused == 1


def test_own_segments_are_numbered_and_ranged():
    cov = FleetCoverage(1, lambda p, q: None, min_length_m=0.5)
    for x in itertools.chain([0.0, 0.1, 0.2], np.arange(0.6, 5.0, 0.6)):
        cov.observe_own((x, 0.0))
    n = len(cov.own)
    assert n == 1 + len(np.arange(0.6, 5.0, 0.6))  # the first point, then one per 0.6 m step
    first, segs, version = cov.own_range(2, 3)
    assert first == 2 and segs.shape == (3, 2, 2) and version == 0
    np.testing.assert_allclose(segs[0, 1], segs[1, 0])
