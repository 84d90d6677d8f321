"""The UDP fault proxy: forwards both ways, and its loss, duplication, reordering, delay and
blackout do what they say, counted, with a seeded RNG (loopback, free ports)."""

from __future__ import annotations

import socket
import time

import pytest

from testkit.faultproxy import FaultProxy, LinkFaults


class Ends:
    """A 'vehicle' socket the proxy forwards to and a 'companion' socket sending through it."""

    def __init__(self):
        self.vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.vehicle.bind(("127.0.0.1", 0))
        self.vehicle.settimeout(2.0)
        self.companion = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.companion.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.companion.bind(("127.0.0.1", 0))
        self.companion.settimeout(2.0)

    def close(self):
        self.vehicle.close()
        self.companion.close()


def recv_all(sock, n, timeout=2.0):
    """Up to ``n`` datagrams, waiting at most ``timeout`` for each."""
    out = []
    sock.settimeout(timeout)
    for _ in range(n):
        try:
            out.append(sock.recv(65535))
        except socket.timeout:
            break
    return out


@pytest.fixture
def ends():
    e = Ends()
    yield e
    e.close()


@pytest.mark.timeout(30)
def test_clean_proxy_forwards_both_ways_in_order(ends):
    with FaultProxy(ends.vehicle.getsockname()) as proxy:
        for i in range(200):
            ends.companion.sendto(b"up%03d" % i, ("127.0.0.1", proxy.port))
        got = recv_all(ends.vehicle, 200)
        assert got == [b"up%03d" % i for i in range(200)]
        assert proxy.client_heard.wait(1.0) and proxy.client == ends.companion.getsockname()
        back = ends.vehicle.getsockname()
        for i in range(100):  # the vehicle answers the proxy's upstream socket
            ends.vehicle.sendto(b"dn%03d" % i, proxy._back.getsockname())
        assert recv_all(ends.companion, 100) == [b"dn%03d" % i for i in range(100)]
        c = proxy.snapshot()
    assert c["up"]["received"] == c["up"]["forwarded"] == 200
    assert c["down"]["received"] == c["down"]["forwarded"] == 100
    assert back


@pytest.mark.timeout(30)
def test_loss_duplicates_reordering_are_counted_and_seeded(ends):
    faults = LinkFaults(loss=0.2, duplicate=0.1, reorder=0.1, jitter_s=0.0005, reorder_hold_s=0.005)
    results = []
    for _ in range(2):
        with FaultProxy(ends.vehicle.getsockname(), up=faults, seed=3) as proxy:
            n = 2000
            for i in range(n):
                ends.companion.sendto(i.to_bytes(4, "big"), ("127.0.0.1", proxy.port))
                if i % 50 == 0:
                    time.sleep(0.001)  # pacing only: keep the receive buffers small
            got = [int.from_bytes(d, "big") for d in recv_all(ends.vehicle, 5000, timeout=0.5)]
            c = proxy.snapshot()["up"]
        results.append(c)
        assert c["received"] == n
        assert 0.15 * n < c["dropped_loss"] < 0.25 * n
        assert c["duplicated"] > 0.05 * n and c["reordered"] > 0.05 * n
        assert len(got) == c["forwarded"] == n - c["dropped_loss"] + c["duplicated"]
        assert len(set(got)) == n - c["dropped_loss"]
        assert any(b < a for a, b in zip(got, got[1:])), "no datagram came out of order"
    # the same seed and the same traffic: the same loss, duplication and reordering decisions
    assert results[0]["dropped_loss"] == results[1]["dropped_loss"]
    assert results[0]["duplicated"] == results[1]["duplicated"]


@pytest.mark.timeout(30)
def test_delay_and_blackout(ends):
    with FaultProxy(ends.vehicle.getsockname(), up=LinkFaults(delay_s=0.05)) as proxy:
        t0 = time.monotonic()
        ends.companion.sendto(b"late", ("127.0.0.1", proxy.port))
        assert ends.vehicle.recv(100) == b"late"
        assert time.monotonic() - t0 >= 0.049
        proxy.set_faults("up", LinkFaults())
        rec = proxy.blackout("up", 0.3)
        for i in range(20):
            ends.companion.sendto(b"x", ("127.0.0.1", proxy.port))
        assert recv_all(ends.vehicle, 1, timeout=0.1) == []
        while time.time() < rec["end"] + 0.01:  # bounded by the 0.3 s window
            time.sleep(0.01)
        ends.companion.sendto(b"after", ("127.0.0.1", proxy.port))
        assert ends.vehicle.recv(100) == b"after"
        c = proxy.snapshot()["up"]
    assert c["dropped_blackout"] == 20 and c["delayed"] == 1


def test_inject_and_bad_arguments(ends):
    with FaultProxy(ends.vehicle.getsockname()) as proxy:
        assert proxy.inject("up", b"hello")
        assert ends.vehicle.recv(100) == b"hello"
        assert not proxy.inject("down", b"nobody yet")  # no companion heard yet
        with pytest.raises(ValueError):
            proxy.inject("sideways", b"")
        with pytest.raises(ValueError):
            proxy.blackout("down", -1)
    with pytest.raises(ValueError):
        LinkFaults(loss=1.5)
    with pytest.raises(ValueError):
        FaultProxy(("127.0.0.1", 1), host="0.0.0.0")
    assert LinkFaults(jitter_s=0.03).scaled(50).jitter_s == pytest.approx(0.0006)


@pytest.mark.timeout(10)
def test_stops_by_itself_after_its_lifetime(ends):
    proxy = FaultProxy(ends.vehicle.getsockname(), lifetime_s=0.2).start()
    proxy._thread.join(3.0)
    assert not proxy._thread.is_alive()
    proxy.stop()
