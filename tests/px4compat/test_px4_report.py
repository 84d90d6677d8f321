"""``sitl-stub --px4-compat-report`` lists what the stub's own tables dispatch on."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as M

from sitl_stub.cli import main
from sitl_stub.commands import COMMANDS
from sitl_stub.gains import GAINS, RATE_K
from sitl_stub.params import PX4_PARAMS
from sitl_stub.router import HANDLERS
from sitl_stub.telemetry import STREAMS


def test_report_has_a_row_per_handled_message_command_stream_and_mode(capsys):
    assert main(["--px4-compat-report"]) == 0
    out = capsys.readouterr().out.splitlines()
    handled = {line.split()[1] for line in out if line.startswith("handles")}
    assert handled == {M.mavlink_map[mid].msgname for mid in HANDLERS}
    assert {"MISSION_ITEM_INT", "PING", "FILE_TRANSFER_PROTOCOL"} <= handled
    commands = {line.split()[1] for line in out if line.startswith("commands")}
    assert commands == {M.enums["MAV_CMD"][c].name for c in COMMANDS}
    assert {"MAV_CMD_NAV_RETURN_TO_LAUNCH", "MAV_CMD_DO_REPOSITION"} <= commands
    streams = {line.split()[1] for line in out if line.startswith("streams")}
    assert len(streams) == len(STREAMS) and "GPS_RAW_INT" in streams
    modes = {line.split()[1] for line in out if line.startswith("modes")}
    assert {"AUTO.MISSION", "AUTO.RTL", "OFFBOARD"} <= modes
    assert any(line.startswith("params") and str(len(PX4_PARAMS)) in line for line in out)
    rates = {line.split()[1]: line.split()[2] for line in out if line.startswith("streams")}
    assert (rates["ODOMETRY"], rates["HIGHRES_IMU"]) == ("30", "50")   # PX4's onboard link
    live = next(line for line in out if "controller parameters" in line)
    assert all(name in live for name in list(GAINS) + list(RATE_K))
    assert "MC_ROLL_P" in live and "MPC_TILTMAX_AIR" in live
