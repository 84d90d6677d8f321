"""A Foxglove WebSocket client on a live flight (issue 16): ``companion run --live`` against the
stub; the client subscribes to the pose and map channels and receives them while it flies (and
a second viewer that subscribes to everything and then never reads holds nothing up)."""

from __future__ import annotations

import json
import socket

import pytest
from mcap.reader import make_reader

from companion.logs.mcap import MCAP_NAME, TOPICS
from testkit.launch import CompanionProcess, StubProcess
from testkit.foxglove_client import SUBPROTOCOLS, FoxgloveClient


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(240)
def test_a_foxglove_client_sees_the_pose_and_the_map_while_the_stub_flies(tmp_path):
    port = _free_tcp_port()
    log_dir = tmp_path / "live"
    with StubProcess(speed=2.0, lockstep=True) as stub:
        with CompanionProcess(["--url", stub.companion_url, "--log-dir", str(log_dir), "--duration", "12",
                               "--estimator", "--live", "--live-port", str(port)]) as comp:
            assert comp.wait_for_line(f"live view on ws://127.0.0.1:{port}", 60) is not None, comp.stderr
            client = FoxgloveClient(f"ws://127.0.0.1:{port}")
            assert client.subprotocol in SUBPROTOCOLS
            assert client.wait_for(lambda: set(client.topics()) >= set(TOPICS), 10)
            assert {t: c["schemaName"] for t, c in client.topics().items()} == TOPICS  # Foxglove's schemas
            client.subscribe(["/vehicle/pose", "/map", "/score"])
            stalled = FoxgloveClient(f"ws://127.0.0.1:{port}")  # subscribes to everything, never reads again
            stalled.wait_for(lambda: set(stalled.topics()) >= set(TOPICS), 10)
            stalled.subscribe_all()
            # the map was published before we subscribed: it is repeated for a late subscriber
            got = client.wait_for(lambda: len(client.messages.get("/vehicle/pose", [])) >= 50
                                  and client.messages.get("/map"), 60)
            assert got, {k: len(v) for k, v in client.messages.items()}
            surveying = comp.wait_for_line("[phase] survey for up to", 60) is not None
            client.wait_for(lambda: client.messages.get("/score"), 30)
            client.wait_for(lambda: comp.proc.poll() is not None, 120)  # watch until the flight ends
            client.close()
            assert comp.wait(120) == 0, comp.stdout + comp.stderr  # a viewer that stalls holds nothing up
            stalled.close()
    assert surveying
    poses = client.messages["/vehicle/pose"]
    times = [t for t, _ in poses]
    assert times == sorted(times) and times[-1] > times[0]  # vehicle time moves on while we watch
    # the simulated estimator's maps reach the viewer as they are made, after the first (sent
    # again, at its own time, to every subscriber when one subscribes late)
    maps = client.messages["/map"]
    first = maps[0][1]
    updates = [t for t, data in maps if data != first]
    assert maps[0][0] == 0 and all(data == first for t, data in maps if t == 0)
    assert len(updates) >= 1 and all(t > 0 for t in updates) and updates == sorted(updates)
    score = json.loads(client.messages["/score"][-1][1])
    assert 0.0 <= score["score"] <= 1.0 and score["survey_left_s"] >= 0.0
    # what the viewer saw live is in the log: the same poses, stamped the same
    with open(log_dir / MCAP_NAME, "rb") as f:
        logged = {m.log_time for _s, _c, m in make_reader(f).iter_messages(topics=["/vehicle/pose"])}
    assert set(times) <= logged
    _log_agrees_with_ticks_and_tlog(log_dir)
    # the score and RMSE shown live end where the report ends (same rule: survey, from convergence)
    report = json.loads((log_dir / "report.json").read_text())
    with open(log_dir / MCAP_NAME, "rb") as f:
        last = [json.loads(m.data) for _s, _c, m in make_reader(f).iter_messages(topics=["/score"])][-1]
    assert last["rmse_m"] == pytest.approx(report["tracking_rmse_m"], rel=0.1)
    assert last["score_total"] == pytest.approx(report["surveillance_score"]["trajectory"], abs=0.01)


def _log_agrees_with_ticks_and_tlog(log_dir):
    """flight.mcap of a real flight: one pose per tick of ticks.npz (same times), one setpoint
    per streaming tick = per SET_ATTITUDE_TARGET in flight.tlog, poses inside the tlog's span."""
    import numpy as np
    from pymavlink import mavutil

    from companion.logs.mcap_read import read_mcap_ticks

    with np.load(log_dir / "ticks.npz") as z:
        t, streaming = z["t"], int((z["streaming"] > 0.5).sum())
    with open(log_dir / MCAP_NAME, "rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        counts = {c.topic: s.statistics.channel_message_counts.get(cid, 0) for cid, c in s.channels.items()}
        pose_ns = [m.log_time for _s, _c, m in reader.iter_messages(topics=["/vehicle/pose"], log_time_order=True)]
    assert counts["/vehicle/pose"] == len(t)
    assert len(read_mcap_ticks(log_dir / MCAP_NAME)["t"]) == len(t)  # every tick, in companion.Ticks batches
    np.testing.assert_array_equal(pose_ns, np.round(t * 1e9).astype(np.int64))
    tlog = mavutil.mavlink_connection(str(log_dir / "flight.tlog"), dialect="common")
    sent, lpn_ms = 0, []
    while (msg := tlog.recv_match(blocking=False)) is not None:
        if msg.get_type() == "SET_ATTITUDE_TARGET":
            sent += 1
        elif msg.get_type() == "LOCAL_POSITION_NED":
            lpn_ms.append(msg.time_boot_ms)
    assert counts["/setpoint"] == counts["/setpoint/attitude"] == counts["/tracking/error"] == streaming == sent
    assert lpn_ms[0] / 1e3 - 1e-6 <= t[0] and t[-1] <= lpn_ms[-1] / 1e3 + 1e-6
