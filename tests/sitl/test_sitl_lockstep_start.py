"""The stream's start in lockstep: the first setpoint engages lockstep within a pose (issue 13).

Before a client streams, a ``--speed inf --lockstep`` stub runs free and reads its socket only
when its loop yields (every 2 ms of wall time, tens of poses); the second setpoint then answered
a pose 16-64 periods after the first. A client process that reads every pose, stays silent for a
while, then answers the newest pose of each read with a stamped SET_ATTITUDE_TARGET (as the
companion does) must see its first setpoint read within 3 pose periods of the pose it answers
and every later one answer a pose at most 3 periods after the one before, counted from the
stub's ``.tlog``; with the event-loop wait (in-process servers) and with the
blocking one of ``sitl-stub`` (``exclusive_loop``).
"""

import asyncio
import subprocess
import sys

import numpy as np
import pytest
from pymavlink import mavutil

from sitl_stub.config import SimConfig
from sitl_stub.server import StubServer

from sitl_helpers import free_udp_port

_CLIENT = r"""
import socket, sys
from pymavlink.dialects.v20 import common as M
port, out_port, silent, answers = (int(a) for a in sys.argv[1:5])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", out_port))
s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
s.settimeout(5.0)
mav = M.MAVLink(None, 1, 191); rx = M.MAVLink(None)
dst = ("127.0.0.1", port)
s.sendto(mav.heartbeat_encode(18, 8, 0, 0, 0).pack(mav), dst)
seen = sent = 0
while sent < answers:
    datagrams = [s.recv(65536)]
    s.setblocking(False)
    try:
        while True:
            datagrams.append(s.recv(65536))
    except BlockingIOError:
        pass
    s.settimeout(5.0)
    newest = None
    for d in datagrams:
        for m in rx.parse_buffer(d) or []:
            if m.get_type() == "LOCAL_POSITION_NED":
                seen += 1
                newest = m
    if newest is not None and seen > silent:
        s.setblocking(False)  # the newest pose at the send: drain once more (the stamp the test measures from)
        try:
            while True:
                for m in rx.parse_buffer(s.recv(65536)) or []:
                    if m.get_type() == "LOCAL_POSITION_NED":
                        seen += 1
                        newest = m
        except BlockingIOError:
            pass
        s.settimeout(5.0)
        sp = mav.set_attitude_target_encode(newest.time_boot_ms, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.0)
        mav.seq = (mav.seq + 1) & 255
        s.sendto(sp.pack(mav), dst)
        sent += 1
print(seen, sent)
"""


def _setpoint_stamps(tlog, boot_unix_us: int) -> tuple[np.ndarray, np.ndarray]:
    """The setpoints' stamps (the pose each answers, ms) and when the stub read each (sim ms)."""
    conn = mavutil.mavlink_connection(str(tlog))
    stamps, read = [], []
    while (msg := conn.recv_match(type="SET_ATTITUDE_TARGET")) is not None:
        stamps.append(msg.time_boot_ms)
        read.append((msg._timestamp * 1e6 - boot_unix_us) / 1e3)
    conn.close()
    return np.asarray(stamps, dtype=float), np.asarray(read, dtype=float)


async def _fly(tmp_path, silent: int, answers: int, exclusive: bool):
    port = free_udp_port()
    tlog = tmp_path / "stub.tlog"
    async with StubServer(SimConfig(), bind_port=0, remote=("127.0.0.1", port), speed=float("inf"),
                          lockstep=True, tlog_path=tlog, exclusive_loop=exclusive) as stub:
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-c", _CLIENT, str(stub.port), str(port), str(silent), str(answers),
            stdout=subprocess.PIPE)
        out, _ = await asyncio.wait_for(proc.communicate(), 60)
        counters = stub.counters
        boot = stub.telemetry.boot_unix_us
    return _setpoint_stamps(tlog, boot), out.decode().split(), counters


@pytest.mark.parametrize("exclusive", [False, True], ids=["event-loop wait", "blocking wait"])
async def test_the_second_setpoint_answers_a_pose_at_most_three_periods_later(tmp_path, exclusive):
    (stamps, read), out, counters = await _fly(tmp_path, silent=150, answers=300, exclusive=exclusive)
    assert out[1] == "300" and stamps.size == 300
    # the first setpoint is read within a pose or two of the newest pose the client had when it
    # sent it (the stub reads its socket after every pose while it runs free; 2 ms of wall
    # time, tens of poses, before): measured from the client's send, so a client descheduled
    # before it answers (a loaded machine) is not counted against the stub
    assert read[0] - stamps[0] <= 3 * 20.0, (read[0], stamps[0])
    gaps = np.diff(stamps) / 20.0          # LOCAL_POSITION_NED at 50 Hz
    assert gaps[1:].max() <= 3.0, gaps     # lockstep from the first setpoint on
    # every answer released its wait; with the blocking wait, the one for the pose after the
    # client's last answer may end by its timeout before this test's coroutine runs again
    assert counters["lockstep_waits"] >= 250
    assert counters["lockstep_timeouts"] <= (1 if exclusive else 0)
