"""Issue 18: one estimator for a fleet (`map-publish --estimator` with a --flight-log per member)."""

from __future__ import annotations

import json
import math
import struct
import threading
import time

import numpy as np
import pytest

from companion.cli import main
from companion.fleet.estimator_clock import FleetClock
from companion.fleet.frames import to_member_frame
from companion.maps import FileMapSource, GridMap, load_map
from companion.maps.io import parse_map

PRIOR = """type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 1.0, mean: [0.0, 0.0], std: [6.0, 6.0]}
"""


def _append_tlog(path, points):
    """LOCAL_POSITION_NED ``(t, north, east)`` (the member's own frame and clock) appended to ``path``."""
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None, srcSystem=1, srcComponent=1)
    with open(path, "ab") as f:
        for t, x, y in points:
            frame = mav.local_position_ned_encode(int(round(t * 1000)), x, y, -1.5, 0.0, 0.0, 0.0).pack(mav)
            f.write(struct.pack(">Q", 1_700_000_000_000_000 + int(t * 1e6)) + frame)


def test_the_fleet_clock_waits_for_the_slowest_member_and_not_for_a_silent_one():
    clock = FleetClock([0, 1], hold_s=5.0, now=0.0)
    clock.add(0, [(1.0, 0, 0), (2.0, 0, 0), (3.0, 0, 0)], now=0.1)
    assert clock.release(0.2) == []  # member 1 has not started: it holds the clock
    clock.add(1, [(1.5, 9, 9)], now=0.3)
    assert [(t, m) for t, m, _, _ in clock.release(0.4)] == [(1.0, 0), (1.5, 1)]
    assert clock.clock(0.4) == 1.5
    clock.add(0, [(4.0, 0, 0)], now=5.0)  # member 1 silent since 0.3: after 5 s it no longer holds it
    assert [t for t, *_ in clock.release(6.0)] == [2.0, 3.0, 4.0]
    clock.add(1, [(2.5, 9, 9)], now=6.1)  # back, behind what was released: released at once
    assert [(t, m) for t, m, _, _ in clock.release(6.2)] == [(2.5, 1)]
    clock.add(0, [(7.0, 0, 0)], now=6.3)
    assert clock.release(6.4) == [] and [t for t, *_ in clock.flush()] == [7.0]


def _track(t0, t1, start, end, rate=25.0):
    n = int(round((t1 - t0) * rate))
    s = np.arange(n) / rate
    f = s / max(t1 - t0, 1e-9)
    return [(t0 + si, start[0] + fi * (end[0] - start[0]), start[1] + fi * (end[1] - start[1])) for si, fi in zip(s, f)]


def test_two_members_feed_one_map_in_the_shared_frame_and_each_reloads_it_once_per_publication(tmp_path, capsys):
    prior, watched = tmp_path / "prior.yaml", tmp_path / "fleet_map.npz"
    prior.write_text(PRIOR)
    d1, d2 = tmp_path / "vehicle-1", tmp_path / "vehicle-2"
    d1.mkdir(), d2.mkdir()
    (d2 / "fleet.yaml").write_text(json.dumps({"vehicle_id": 2, "home_ned": [0.0, 4.0, 0.0]}))
    homes = {1: (-4.0, 0.0), 2: (0.0, 4.0)}
    # member 1 (home -4,0 given on the command line) flies east along its local north = 6 (shared 2);
    # member 2 (home 0,4 from its fleet.yaml) flies north along its local east = -8 (shared -4)
    legs = {1: lambda a, b: _track(a, b, (6.0, -6.0 + 2.0 * a), (6.0, -6.0 + 2.0 * b)),
            2: lambda a, b: _track(a, b, (-6.0 + 2.0 * a, -8.0), (-6.0 + 2.0 * b, -8.0))}
    _append_tlog(d1 / "flight.tlog", legs[1](0.0, 0.5))
    _append_tlog(d2 / "flight.tlog", legs[2](0.0, 0.5))
    argv = ["map-publish", "--estimator", "--from", str(prior), "--to", str(watched), "--flight-log", f"{d1}@-4,0",
            "--flight-log", str(d2), "--period", "2", "--regrow", "1e9", "--idle-exit", "4", "--quiet"]
    codes = []
    worker = threading.Thread(target=lambda: codes.append(main(argv)), daemon=True)
    worker.start()
    deadline = time.monotonic() + 10
    while not watched.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    sources = {k: FileMapSource(watched, loader=lambda data, path, limits, h=homes[k]: to_member_frame(parse_map(data, path, limits), h),
                                initial=to_member_frame(load_map(watched), homes[k])) for k in (1, 2)}

    def next_map(k, timeout=6.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = sources[k].poll()
            if m is not None:
                return m
            time.sleep(0.05)
        return None

    for period in range(3):  # chunks of 2 s of vehicle time, member 1 first
        a, b = 0.5 + 2.0 * period, 0.5 + 2.0 * (period + 1)
        _append_tlog(d1 / "flight.tlog", legs[1](a, b))
        time.sleep(0.6)  # the estimator reads member 1's chunk ...
        assert sources[1].poll() is None  # ... and waits for member 2 (the slower clock)
        _append_tlog(d2 / "flight.tlog", legs[2](a, b))
        maps = {k: next_map(k) for k in (1, 2)}
        assert all(isinstance(m, GridMap) for m in maps.values()), period
        assert sources[1].poll() is None and sources[2].poll() is None  # once per publication
    worker.join(20)
    assert codes == [0]
    assert sources[1].reloads >= 3 and sources[2].reloads >= 3
    shared, h0 = load_map(watched), load_map(prior)
    flown = np.array([[2.0, 4.0], [2.0, 0.0], [-4.0, -4.0], [5.0, -4.0]])  # both members' footprints (shared)
    untouched = np.array([[6.0, 6.0], [-6.0, 6.0], [-8.0, 2.0]])
    assert np.all(shared.value(flown) < 0.5 * h0.value(flown))
    assert np.allclose(shared.value(untouched), h0.value(untouched), rtol=0.05)
    # each member sees the map in its own frame: member 2's own track at its local (0, -8)
    m2 = sources[2].current
    assert m2.value(np.array([0.0, -8.0])) == pytest.approx(shared.value(np.array([0.0, -4.0])), rel=1e-6)
    assert not math.isclose(m2.value(np.array([0.0, -8.0])), h0.value(np.array([0.0, -8.0])))


def test_a_bad_member_home_is_refused_with_exit_2(tmp_path, capsys):
    prior = tmp_path / "prior.yaml"
    prior.write_text(PRIOR)
    for bad in (f"{tmp_path}@1", f"{tmp_path}@x,2", f"{tmp_path}@nan,0"):
        capsys.readouterr()
        assert main(["map-publish", "--estimator", "--from", str(prior), "--to", str(tmp_path / "m.npz"),
                     "--flight-log", bad]) == 2
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1 and "--flight-log" in err[0] and "N,E" in err[0], err


def test_each_track_is_swept_on_its_own():
    from companion.maps.sources import EstimatorConfig, SimulatedEstimator

    def run(tracks):
        est = SimulatedEstimator(load_map_text(PRIOR), EstimatorConfig(period_s=1.0, regrow_time_s=1e9))
        for k in range(10):  # two vehicles hovering 10 m apart, observed alternately
            est.observe((0.0, -5.0), 0.1 * k, track=tracks[0])
            est.observe((0.0, 5.0), 0.1 * k + 0.05, track=tracks[1])
        assert est.observe((0.0, 5.0), 1.5, track=tracks[1]) is not None
        return est.current.value(np.array([[0.0, 0.0], [0.0, -5.0], [0.0, 5.0]]))

    prior = load_map_text(PRIOR).value(np.array([[0.0, 0.0], [0.0, -5.0], [0.0, 5.0]]))
    apart, one = run((0, 1)), run((0, 0))
    assert apart[0] == pytest.approx(prior[0], rel=1e-6)  # nothing swept between the two vehicles
    assert np.all(apart[1:] < 0.3 * prior[1:])
    assert one[0] < 0.3 * prior[0]  # one track: the jumps between them are swept as flown legs


def load_map_text(text):
    return parse_map(text.encode(), "prior.yaml", None)
