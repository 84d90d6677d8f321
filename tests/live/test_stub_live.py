"""``sitl-stub --live``: its own Foxglove server with the true pose, attitude, motors and mode."""

from __future__ import annotations

import json
import socket
import subprocess

import pytest

from sitl_stub.live import TOPICS, check_bind
from mavwire.errors import InputError
from testkit.foxglove_client import FoxgloveClient
from testkit.launch import StubProcess, script


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(120)
def test_the_stub_serves_its_truth_to_a_foxglove_client():
    port = _free_tcp_port()
    with StubProcess(speed=1.0, lockstep=False, extra=["--live", "--live-port", str(port)]):
        client = FoxgloveClient.when_up(f"ws://127.0.0.1:{port}")
        assert client.wait_for(lambda: set(client.topics()) >= set(TOPICS), 10)
        assert {t: c["schemaName"] for t, c in client.topics().items()} == TOPICS
        client.subscribe(["/stub/pose", "/stub/motors", "/stub/attitude"])
        assert client.wait_for(lambda: all(len(client.messages.get(t, [])) >= 10
                                           for t in ("/stub/pose", "/stub/motors", "/stub/attitude")), 20)
        client.close()
    times = [t for t, _ in client.messages["/stub/pose"]]
    assert times == sorted(times) and times[-1] > times[0]  # simulated time runs (real time, not lockstep)
    motors = json.loads(client.messages["/stub/motors"][-1][1])
    assert len(motors["motors"]) == 4 and all(0.0 <= m <= 1.0 for m in motors["motors"])
    att = json.loads(client.messages["/stub/attitude"][-1][1])
    assert abs(att["roll"]) < 0.1 and abs(att["pitch"]) < 0.1  # on the ground, level


def test_a_bad_live_bind_exits_2_with_one_line():
    with pytest.raises(InputError, match="--live-host"):
        check_bind("not an address", 8766)
    proc = subprocess.run(script("sitl-stub") + ["--live", "--live-port", "70000"], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "--live-port" in proc.stderr
