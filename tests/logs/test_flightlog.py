"""FlightLog: chunked ticks on disk, flat memory, unknown fields refused, writes that degrade."""

from __future__ import annotations

import json
import shutil
import time
import tracemalloc

import numpy as np
import pytest

from companion.logs.columns import TICK_COLUMNS
from companion.logs.flightlog import SPOOL_NAME, FlightLog
from companion.logs.record import read_flight_log


def _log_ticks(log, n, t0=0.0):
    for k in range(n):
        t = t0 + 0.02 * k
        log.tick(t=t, position=(k, -k, -1.0), thrust=0.5 + 1e-4 * k, streaming=1.0, sent_wall_s=100.0 + t)


def test_ticks_round_trip_across_chunks(tmp_path):
    log = FlightLog(tmp_path, chunk_ticks=7)
    _log_ticks(log, 50)
    assert len(log) == 50
    mid = log.columns()  # readable mid-flight, spooled chunks and the current one together
    assert mid["t"].shape == (50,) and mid["position"][49, 0] == 49.0
    assert log.save({"x": 1}) == []
    assert not (tmp_path / SPOOL_NAME).exists()
    rec = read_flight_log(tmp_path)
    k = np.arange(50)
    np.testing.assert_allclose(rec.ticks["t"], 0.02 * k)
    np.testing.assert_allclose(rec.ticks["position"], np.stack([k, -k, -np.ones(50)], axis=1))
    np.testing.assert_allclose(rec.ticks["thrust"], 0.5 + 1e-4 * k)
    np.testing.assert_allclose(rec.ticks["sent_wall_s"], 100.0 + 0.02 * k)
    assert not rec.ticks["velocity"].any() and not rec.ticks["q"].any()  # missing columns stay 0
    assert rec.meta == {"x": 1, "log_errors": []}
    assert set(rec.ticks) == set(TICK_COLUMNS)


def test_unknown_field_is_an_error_at_the_first_tick(tmp_path):
    log = FlightLog(tmp_path)
    with pytest.raises(ValueError, match="unknown field 'postion'"):
        log.tick(t=0.0, postion=(1.0, 2.0, 3.0))
    assert len(log) == 0
    log.tick(t=1.0)
    assert log.columns()["position"].sum() == 0.0  # the refused tick left nothing behind


def test_memory_is_flat_in_flight_length(tmp_path):
    log = FlightLog(tmp_path, chunk_ticks=512)
    p = np.array([1.0, 2.0, -1.0])
    n = 20_000
    tracemalloc.start()
    try:
        for k in range(n):
            log.tick(t=0.02 * k, position=p, velocity=p, q=(1.0, 0.0, 0.0, 0.0), streaming=1.0)
            if k % 64 == 0:
                time.sleep(0)  # a control loop waits for the next pose: the writer gets its turn
            if k == n // 10:
                log._rows.join()
                at10 = tracemalloc.get_traced_memory()[0]
        log._rows.join()
        at90 = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    # the old columns grew 8 B per float per tick (> 2 MB here); chunks on disk keep it flat
    assert at90 - at10 < 100_000, (at10, at90)
    assert (tmp_path / SPOOL_NAME).stat().st_size >= (n // 512) * 512 * 8 * sum(TICK_COLUMNS.values())
    log.save()
    assert len(read_flight_log(tmp_path).ticks["t"]) == n


def test_disk_full_stops_ticks_once_and_keeps_going(tmp_path):
    log = FlightLog(tmp_path, chunk_ticks=4, spool_path="/dev/full")
    _log_ticks(log, 40)  # never raises into the control loop
    log.close()
    errors = [e for e in log.events if e["kind"] == "log_error"]
    assert len(errors) == 1 and "No space left" in errors[0]["message"]
    assert log.dropped_ticks > 0
    out = log.save({"scenario": "s"})
    assert out[0] == errors[0]["message"]
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["log_errors"][0] == errors[0]["message"]


def test_log_dir_removed_during_flight_is_reported_not_raised(tmp_path):
    d = tmp_path / "log"
    log = FlightLog(d, chunk_ticks=8)
    _log_ticks(log, 20)
    shutil.rmtree(d)
    errors = log.save({"scenario": "s"})
    assert any("ticks.npz" in e and "not written" in e for e in errors)
    assert any("meta.json" in e for e in errors)


def test_save_twice_keeps_the_ticks(tmp_path):
    log = FlightLog(tmp_path, chunk_ticks=4)
    _log_ticks(log, 10)
    assert log.save({}) == []
    log.tick(t=99.0)  # after the save: not part of this log
    assert log.save({"again": True}) == []
    rec = read_flight_log(tmp_path)
    assert len(rec.ticks["t"]) == 10 and rec.meta["again"] is True
