"""Datagram receive times: kernel stamps where the system has them, the read time elsewhere."""

from __future__ import annotations

import socket
import time

import pytest

import mavwire.rxtime as rxtime


@pytest.fixture
def pair():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    yield tx, rx
    tx.close()
    rx.close()


def test_kernel_stamp_is_the_arrival_not_the_read(pair):
    tx, rx = pair
    reader = rxtime.DatagramReader(rx)
    assert reader.kernel
    before = time.time_ns()
    tx.sendto(b"abc", rx.getsockname())
    time.sleep(0.03)
    data, addr, kernel_ns, mono = reader.read()
    read_ns, read_mono = time.time_ns(), time.monotonic()
    assert data == b"abc" and addr[1] == tx.getsockname()[1]
    assert before <= kernel_ns <= read_ns - 25_000_000
    assert mono <= read_mono - 0.025


def test_without_the_option_the_read_time_is_used(pair, monkeypatch):
    tx, rx = pair
    monkeypatch.setattr(rxtime, "_SO_TIMESTAMPNS", None)
    reader = rxtime.DatagramReader(rx)
    assert not reader.kernel
    tx.sendto(b"abc", rx.getsockname())
    time.sleep(0.03)
    before = time.time_ns()
    data, _, kernel_ns, _ = reader.read()
    assert data == b"abc" and kernel_ns >= before       # the read, not the arrival
    rx.setblocking(False)
    with pytest.raises(BlockingIOError):
        reader.read()
