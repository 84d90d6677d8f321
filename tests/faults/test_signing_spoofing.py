"""Nobody else on the link can steer the vehicle: a signed flight with a spoofer on the link.

The stub and the companion share a key (a file written by the test). While the companion
flies test1_circle, a spoofer sends the stub, from its own socket, setpoints and commands that
would ground or crash the vehicle if obeyed (zero thrust, 60 degree tilt, a far position
setpoint, forced disarm, land, POSCTL) unsigned, signed with a wrong key, and replays of genuine
signed frames recorded off the link; and it sends the companion unsigned "vehicle" frames (a
disarmed HEARTBEAT, a pose 57 m away). The flight is unaffected and every spoofed frame is
counted as dropped, by the stub and by the companion.
"""

from __future__ import annotations

import os

import pytest

from testkit.bench.faults import fly
from testkit.spoofer import Spoofer, SpoofThread

from .conftest import DURATION_S

SPOOF_SPEED = 10.0  # fewer setpoints in flight when lockstep engages (see conftest)


@pytest.mark.timeout(120)
def test_spoofed_frames_are_all_dropped_and_the_flight_is_unaffected(tmp_path, clean_run):
    key = os.urandom(32)
    box: dict = {}

    def spoof(flight):
        spoofer = box["spoofer"] = Spoofer(("127.0.0.1", flight.stub.port), lambda: flight.proxy.client)
        assert flight.companion.wait_for_line("[phase] OFFBOARD", 60.0) is not None
        thread = SpoofThread(spoofer, period_s=0.01, max_rounds=5000).start()
        # the companion closes its link after landing: stop spoofing it before that
        flight.companion.wait_for_line("[phase] landing", 60.0)
        spoofer.companion_enabled.clear()
        # and the stub once the vehicle is down, so it has read them all before it is stopped
        flight.companion.wait_for_line("[phase] landed and disarmed", 60.0)
        thread.stop()
        box["rounds"] = thread.rounds

    def record(direction, data):
        if "spoofer" in box:
            box["spoofer"].record(direction, data)

    signed = fly("signed clean", tmp_path / "signed", speed=SPOOF_SPEED, duration_s=DURATION_S, signing_key=key)
    run = fly("spoofed", tmp_path / "spoof", speed=SPOOF_SPEED, duration_s=DURATION_S, signing_key=key,
              action=spoof, tap=record)
    spoofer = box["spoofer"]
    forms = spoofer.by_form()
    sent_to_vehicle = spoofer.to_vehicle_total()

    # the flight: completed, landed, disarmed, tracking as good as without the spoofer
    assert run.returncode == 0, run.explain()
    assert run.landed and run.disarmed and run.report["landed"] and run.report["disarmed"]
    assert run.failsafes() == [] and run.report["error"] is None
    for ref in (signed, clean_run):
        assert ref.returncode == 0, ref.explain()
        assert run.rmse_m <= 1.10 * ref.rmse_m, (run.rmse_m, ref.rmse_m, run.lag_ticks, ref.lag_ticks)

    # every spoofed frame was sent, and dropped by the stub for the right reason
    assert box["rounds"] > 20 and spoofer.recorded > 50
    assert forms["unsigned"] > 100 and forms["bad_signature"] > 100 and forms["replayed"] > 100
    assert spoofer.sent["send_failed"] == 0
    stub = run.stub_counters
    assert stub["unsigned"] == forms["unsigned"]
    assert stub["bad_signature"] == forms["bad_signature"]
    assert stub["replayed"] == forms["replayed"]
    assert stub["unsigned"] + stub["bad_signature"] + stub["replayed"] == sent_to_vehicle
    # ... and none of them was obeyed: every setpoint and command the stub took was the companion's
    assert stub["setpoints"] == _companion_setpoints(run)
    assert stub["commands"] == run.report["link"]["commands_sent"]
    assert stub["foreign_target"] == 0 and stub["malformed"] == 0

    # the companion refused every unsigned frame "from the vehicle" while signing is on
    companion = run.report["link"]["dropped"]
    assert spoofer.sent["unsigned_to_companion"] > 50
    assert companion.get("unsigned", 0) == spoofer.sent["unsigned_to_companion"]
    assert signed.report["link"]["dropped"].get("unsigned", 0) == 0


def _companion_setpoints(run) -> int:
    """SET_ATTITUDE_TARGET frames the companion sent (its flight.tlog)."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(run.log_dir / "flight.tlog"))
    n = 0
    while True:
        m = log.recv_match(type="SET_ATTITUDE_TARGET")
        if m is None:
            return n
        n += 1


# ------------------------------------------------------------------ in-process, no flight
import asyncio  # noqa: E402
import socket  # noqa: E402
import time  # noqa: E402

from pymavlink.dialects.v20 import common as M  # noqa: E402

from companion.config import LinkConfig  # noqa: E402
from companion.mavlink_io.errors import LinkError  # noqa: E402
from companion.mavlink_io.signing import SigningConfig  # noqa: E402
from companion.mavlink_io.vehicle import Vehicle  # noqa: E402


def _sender(key=None):
    mav = M.MAVLink(None, 1, 1)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)
    return mav


def _frame(mav, msg):
    buf = bytes(msg.pack(mav))
    mav.seq = (mav.seq + 1) & 0xFF
    return buf


@pytest.mark.timeout(30)
async def test_companion_ignores_unsigned_vehicle_frames_when_signing_is_on():
    key = os.urandom(32)
    vehicle = await Vehicle.open("udpin://127.0.0.1:0", LinkConfig(), signing=SigningConfig(key))
    port = vehicle.transport.local_address[1]
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            plain, wrong = _sender(), _sender(os.urandom(32))
            hb = M.MAVLink_heartbeat_message(2, 12, 128 | 1, 6 << 16, 4, 3)
            lpn = M.MAVLink_local_position_ned_message(1000, 40.0, -40.0, -30.0, 0, 0, 0)
            for _ in range(20):
                s.sendto(_frame(plain, hb), ("127.0.0.1", port))
                s.sendto(_frame(plain, lpn), ("127.0.0.1", port))
                s.sendto(_frame(wrong, hb), ("127.0.0.1", port))
            with pytest.raises(LinkError):
                await vehicle.wait_autopilot(0.5)
            dropped = vehicle.drop_counts()
            assert dropped["unsigned"] == 40 and dropped["bad_signature"] == 20
            assert vehicle.autopilot is None and vehicle.pose is None and not vehicle.armed
            # the same HEARTBEAT signed with the link's key is heard
            s.sendto(_frame(_sender(key), hb), ("127.0.0.1", port))
            assert await vehicle.wait_autopilot(2.0) == (1, 1)
            assert vehicle.armed
    finally:
        await vehicle.close()


@pytest.mark.timeout(30)
async def test_unsigned_heartbeat_does_not_redirect_the_signed_stubs_telemetry():
    from sitl_stub.server import StubServer

    key = os.urandom(32)
    owner = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    owner.bind(("127.0.0.1", 0))
    owner.setblocking(False)
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder.bind(("127.0.0.1", 0))
    intruder.setblocking(False)
    stub = await StubServer(bind_port=0, remote=owner.getsockname(), speed=20.0, signing_key=key,
                            bind_host="127.0.0.1").start()
    try:
        hb = M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)  # a GCS, unsigned
        intruder.sendto(_frame(_sender(), hb), ("127.0.0.1", stub.port))
        await stub.wait_until(lambda s: s.inbound.counters["accepted"] >= 1, 2.0)
        await asyncio.sleep(0.2)  # let telemetry flow (a negative check: nothing may arrive)
        try:
            got = intruder.recv(65535)
        except BlockingIOError:
            got = None
        assert got is None, "the stub now sends its telemetry to the intruder"
        assert stub.remote == owner.getsockname()
    finally:
        await stub.stop()
        owner.close()
        intruder.close()
