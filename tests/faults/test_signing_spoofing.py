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

from companion.bench.faults import fly
from companion.spoofer import Spoofer, SpoofThread

from .conftest import DURATION_S, SPEED


@pytest.mark.timeout(120)
def test_spoofed_frames_are_all_dropped_and_the_flight_is_unaffected(tmp_path, clean_run):
    key = os.urandom(32)
    box: dict = {}

    def spoof(flight):
        spoofer = box["spoofer"] = Spoofer(("127.0.0.1", flight.stub.port), lambda: flight.proxy.client)
        assert flight.companion.wait_for_line("[phase] OFFBOARD", 60.0) is not None
        thread = SpoofThread(spoofer, period_s=0.005, max_rounds=5000).start()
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

    signed = fly("signed clean", tmp_path / "signed", speed=SPEED, duration_s=DURATION_S, signing_key=key)
    run = fly("spoofed", tmp_path / "spoof", speed=SPEED, duration_s=DURATION_S, signing_key=key,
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
    assert stub["replay"] == forms["replayed"]
    assert stub["unsigned"] + stub["bad_signature"] + stub["replay"] == sent_to_vehicle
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
