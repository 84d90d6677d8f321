"""A damaged flight log folder is refused with one line naming the file, never a traceback."""

from __future__ import annotations

import json

import numpy as np
import pytest

from companion.cli import main
from companion.errors import InputError
from companion.logs.flightlog import FlightLog
from companion.logs.record import read_flight_log
from companion.maps import GridMap


def _good_log(d):
    log = FlightLog(d, chunk_ticks=16)
    for k in range(40):
        log.tick(t=0.02 * k, position=(0.1 * k, 0.0, -1.0), streaming=1.0, surveying=1.0, airborne=1.0)
    log.waypoint((1.0, 2.0, -1.0), "GLOBAL", 0.1)
    log.map_used(0.0, GridMap(np.ones((11, 11)), (-5.0, -5.0), 1.0))
    log.event("phase", "survey", 0.0)
    log.save({"outcome": {"landed": True, "disarmed": True}})
    return d


def _truncate(path, keep=0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


DAMAGE = {
    "truncated ticks.npz": (lambda d: _truncate(d / "ticks.npz"), "ticks.npz: unreadable, damaged or truncated"),
    "empty ticks.npz": (lambda d: (d / "ticks.npz").write_bytes(b""), "ticks.npz: unreadable"),
    "no ticks": (lambda d: (d / "ticks.npz").unlink(), "not a flight log folder (no ticks.npz, no flight.mcap)"),
    "bad events JSON": (lambda d: (d / "events.json").write_text("[{"), "events.json: not valid JSON"),
    "events not a list": (lambda d: (d / "events.json").write_text('{"a": 1}'), "events.json: expected a JSON list"),
    "events of strings": (lambda d: (d / "events.json").write_text('["a"]'), "events.json: every event must be a JSON object"),
    "meta not an object": (lambda d: (d / "meta.json").write_text("[1]"), "meta.json: expected a JSON dict"),
    "deep JSON": (lambda d: (d / "meta.json").write_text("[" * 100_000), "meta.json: not valid JSON"),
    "truncated map.npz": (lambda d: _truncate(d / "map.npz"), "map.npz: unreadable, damaged or truncated"),
    "bad waypoints": (lambda d: (d / "waypoints.csv").write_text("north,east,down,state,t\nx,1,2,S,0\n"), "waypoints.csv: line 2"),
    "column of wrong shape": (
        lambda d: np.savez(d / "ticks.npz", **{**dict(np.load(d / "ticks.npz")), "position": np.zeros(40)}),
        "column 'position' has shape (40,)",
    ),
    "columns of unequal length": (
        lambda d: np.savez(d / "ticks.npz", **{**dict(np.load(d / "ticks.npz")), "thrust": np.zeros(39)}),
        "column 'thrust' has 39 rows",
    ),
    "string column": (
        lambda d: np.savez(d / "ticks.npz", **{**dict(np.load(d / "ticks.npz")), "t": np.array(["a"] * 40)}),
        "column 't' is not numeric",
    ),
}


def test_the_good_log_reads(tmp_path):
    rec = read_flight_log(_good_log(tmp_path))
    assert len(rec.ticks["t"]) == 40 and len(rec.maps) == 1 and rec.waypoints[0][3] == "GLOBAL"


@pytest.mark.parametrize("case", sorted(DAMAGE))
def test_damaged_folder_is_refused(case, tmp_path):
    damage, fragment = DAMAGE[case]
    d = _good_log(tmp_path)
    damage(d)
    with pytest.raises(InputError) as err:
        read_flight_log(d)
    assert fragment in str(err.value)


@pytest.mark.parametrize("case", ["truncated ticks.npz", "bad events JSON", "truncated map.npz", "string column"])
def test_companion_report_exits_2_with_one_line(case, tmp_path, capsys):
    damage, fragment = DAMAGE[case]
    d = _good_log(tmp_path)
    damage(d)
    assert main(["report", str(d), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err
