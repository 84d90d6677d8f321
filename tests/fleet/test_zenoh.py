"""Two and three fleet members over Zenoh, in-process sessions on loopback TCP."""

import socket
import time

import numpy as np
import pytest

from companion.fleet.node import FleetNode
from companion.fleet.settings import FleetConfig
from companion.fleet.zenoh_bus import ZenohBus
from companion.maps import GaussianMixture

pytest.importorskip("zenoh")

MAP = GaussianMixture.from_std(np.full(4, 0.25), [[-8.0, -8.0], [-8.0, 8.0], [8.0, -8.0], [8.0, 8.0]],
                               np.full((4, 2), 1.5), bounds=(-12.0, 12.0, -12.0, 12.0))


def _ports(n):
    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _members(n, prefix):
    ports = _ports(n)
    nodes = []
    for k in range(n):
        cfg = FleetConfig(vehicle_id=k + 1, key_prefix=prefix, listen=(f"tcp/127.0.0.1:{ports[k]}",),
                          connect=tuple(f"tcp/127.0.0.1:{p}" for p in ports[:k]), publish_rate_hz=10.0,
                          loss_timeout_s=1.0)
        nodes.append(FleetNode(cfg, ZenohBus(cfg), MAP, altitude_m=1.0 + 2.0 * k))
    return nodes


def _fly(nodes, seconds, starts, stop=None):
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        t = time.monotonic() - t0
        for k, node in enumerate(nodes):
            if stop is not None and k in stop:
                continue
            node.observe(starts[k] + np.array([0.7 * t, 0.0]), t)
            node.step(time.monotonic())
        time.sleep(0.02)


@pytest.mark.parametrize("n", [2, 3])
def test_members_over_zenoh_share_coverage_and_split_the_peaks(n):
    nodes = _members(n, f"test/fleet{n}/{time.monotonic_ns()}")
    starts = [np.array([-10.0 + 3.0 * k, -10.0 + 7.0 * k]) for k in range(n)]
    try:
        _fly(nodes, 3.0, starts)
        for k, node in enumerate(nodes):
            others = {p.vehicle_id for p in node.live_peers()}
            assert others == {j + 1 for j in range(n)} - {k + 1}
            for j, other in enumerate(nodes):
                if j != k:
                    # everything but the last publish periods' segments arrived and was merged
                    assert node.coverage.held(j + 1) >= len(other.coverage.own) - 4
            assert node.refused == 0
        firsts = [node.target() for node in nodes]
        assert None not in firsts and len(set(firsts)) == n  # each flies to its own peak
        d = nodes[0].nearest(np.array([*starts[0], -1.0]))
        assert d is not None and d[2] != 1 and d[1] >= 1.9  # another layer
    finally:
        for node in nodes:
            node.bus.close()


def test_a_member_gone_silent_is_lost_and_its_peak_freed():
    nodes = _members(2, f"test/fleetkill/{time.monotonic_ns()}")
    starts = [np.array([-10.0, -10.0]), np.array([10.0, 10.0])]
    try:
        _fly(nodes, 2.0, starts)
        held_by_2 = [k for k, _ in nodes[1].auction.bundle]
        assert held_by_2
        nodes[1].bus.close()
        _fly(nodes, 2.0, starts, stop={1})
        assert any(kind == "lost" and v == 2 for _, kind, v in nodes[0].events)
        assert nodes[0].live_peers() == []
        assert nodes[0].blocked_tasks() == set()
    finally:
        nodes[0].bus.close()
