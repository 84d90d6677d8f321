"""MAVProxy itself as the ground station (runs when MAVProxy is installed: ``pip install
MAVProxy``); the pymavlink sequence test in ``test_px4_pymavlink.py`` always runs.

MAVProxy 1.8 reads its commands from stdin.  Its ``mode NAME`` cannot command a PX4 vehicle
with pymavlink 2.4 (``set_mode_px4`` is handed PX4's mode tuple and fails inside MAVProxy, for
real PX4 as for the stub), so mode changes go through ``long DO_SET_MODE``, as MAVProxy users
of PX4 do.  ``takeoff 5`` puts 5 in param7, which PX4 reads as AMSL: PX4 >= 1.15 answers
"Already higher than takeoff altitude" and stays on the ground.
"""

from __future__ import annotations

import asyncio
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink import mavutil

from sitl_stub.server import StubServer
from sitl_helpers import free_udp_port

pytest.importorskip("MAVProxy")
pytestmark = pytest.mark.timeout(120)


def _mavproxy() -> str:
    local = Path(sys.executable).with_name("mavproxy.py")
    return str(local) if local.exists() else (shutil.which("mavproxy.py") or "mavproxy.py")


def _tlog_messages(path) -> list:
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    return out


async def test_mavproxy_param_set_arm_modes_takeoff_wp_list_rtl(tmp_path):
    port = free_udp_port()
    tlog = tmp_path / "stub.tlog"
    async with StubServer(bind_port=0, remote=("127.0.0.1", port), speed=3.0,
                          tlog_path=tlog) as stub:
        proc = await asyncio.create_subprocess_exec(
            _mavproxy(), f"--master=udpin:127.0.0.1:{port}", f"--state-basedir={tmp_path}",
            "--default-modules=cmdlong,param,wp,arm,mode,misc",
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env={**os.environ, "PYTHONUNBUFFERED": "1"})

        async def say(line: str):
            proc.stdin.write(line.encode() + b"\n")
            await proc.stdin.drain()
        try:
            # MAVProxy downloads the parameters first; "param set" needs them
            for _ in range(40):
                await say("param set RTL_RETURN_ALT 8")
                if await stub.wait_until(lambda s: s.params.get("RTL_RETURN_ALT") == 8.0, 0.5):
                    break
            assert stub.params.get("RTL_RETURN_ALT") == 8.0
            await say("arm throttle")
            assert await stub.wait_until(lambda s: s.armed, 10)
            await say("long DO_SET_MODE 1 3")                     # POSCTL
            assert await stub.wait_until(lambda s: s.mode == "POSCTL", 10)
            await say("long DO_SET_MODE 1 4 3")                   # AUTO.LOITER (Hold)
            assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER", 10)
            await say("takeoff 5")
            await asyncio.sleep(0.5)
            assert stub.landed and stub.armed
            await say("long NAV_TAKEOFF 0 0 0 nan nan nan nan")   # MIS_TAKEOFF_ALT
            assert await stub.wait_until(lambda s: s.mode == "AUTO.LOITER" and not s.landed
                                         and -s.ground_truth()["position_ned"][2] > 2.2, 30)
            await say("wp list")
            await say("long NAV_RETURN_TO_LAUNCH")
            assert await stub.wait_until(lambda s: s.mode == "AUTO.RTL", 10)
            assert await stub.wait_until(
                lambda s: -s.ground_truth()["position_ned"][2] > 7.0, 30)   # RTL_RETURN_ALT
            assert await stub.wait_until(lambda s: s.landed, 60)
        finally:
            if proc.returncode is None:
                proc.kill()       # MAVProxy's stdin thread ignores SIGTERM
            await proc.wait()
    msgs = _tlog_messages(tlog)
    gcs = [m for m in msgs if m.get_srcSystem() == 255]
    assert any(m.get_type() == "MISSION_REQUEST_LIST" for m in gcs)
    assert any(m.get_type() == "MISSION_COUNT" and m.count == 0 for m in msgs)
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert "Already higher than takeoff altitude" in texts
    takeoffs = [m for m in gcs if m.get_type() == "COMMAND_LONG" and m.command == 22]
    assert takeoffs[0].param7 == 5.0 and math.isnan(takeoffs[-1].param7)
    acks = [m for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert acks and all(a.result == 0 for a in acks)
