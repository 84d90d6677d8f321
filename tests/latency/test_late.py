"""Where the late setpoints fall: `testkit.bench.late` on made-up ticks and collections."""

from __future__ import annotations

import gc
import numpy as np

from testkit.bench.profiled import GcLog
from testkit.bench.late import gc_summary, late_causes, read_gclog


def _ticks(n=40, period=0.02):
    t = np.arange(n) * period
    sent = 100.0 + t + 0.001
    return t, sent, np.zeros(n), np.full(n, 200.0)


def test_each_late_setpoint_gets_its_first_cause():
    t, sent, gmax, tick_us = _ticks()
    # four gaps of 3 periods: remove the setpoints after indices 5, 12, 20, 30
    keep = np.ones(t.size, bool)
    for i in (6, 7, 13, 14, 21, 22, 31, 32):
        keep[i] = False
    gmax[23:] = 1.0                  # a waypoint appended at the gap after index 20 (tick 23)
    tick_us[33] = 25_000.0           # the tick closing the gap after 30 took a period and more
    gcs = [{"t": sent[5] + 0.01, "gen": 2, "wall_ms": 5.0, "cpu_ms": 4.0},     # inside gap 1
           {"t": sent[12] - 0.002, "gen": 1, "wall_ms": 4.0, "cpu_ms": 1.0},   # overlaps gap 2
           {"t": sent[30] - 0.01, "gen": 2, "wall_ms": 1.0, "cpu_ms": 1.0}]    # ends before gap 4
    t, sent, gmax, tick_us = t[keep], sent[keep], gmax[keep], tick_us[keep]
    got = late_causes(t, sent, gmax, tick_us, 0.02, gcs)
    assert got == {"gc2": 1, "gc1": 1, "waypoint": 1, "long tick": 1, "other": 0}
    # the same ticks with nothing around them: all "other"
    assert late_causes(t, sent, np.zeros_like(gmax), np.full_like(tick_us, 100.0), 0.02, []) == \
        {"gc2": 0, "gc1": 0, "waypoint": 0, "long tick": 0, "other": 4}
    # on time: nothing counted
    t2, s2, g2, k2 = _ticks()
    assert sum(late_causes(t2, s2, g2, k2, 0.02, gcs).values()) == 0


def test_gc_summary_counts_the_window_only():
    gcs = [{"t": 1.0, "gen": 0, "wall_ms": 0.1, "cpu_ms": 0.1}, {"t": 2.0, "gen": 2, "wall_ms": 30.0, "cpu_ms": 12.0},
           {"t": 2.5, "gen": 2, "wall_ms": 9.0, "cpu_ms": 8.0}, {"t": 9.0, "gen": 2, "wall_ms": 99.0, "cpu_ms": 99.0}]
    s = gc_summary(gcs, 1.5, 3.0)
    assert s[0]["n"] == 0 and s[1]["n"] == 0
    assert s[2] == {"n": 2, "cpu_ms": 20.0, "max_cpu_ms": 12.0, "max_wall_ms": 30.0}


def test_profiled_gclog_records_each_collection_and_reads_back(tmp_path):
    path = tmp_path / "gc.jsonl"
    log = GcLog()
    gc.callbacks.append(log)
    try:
        gc.collect(2)
        gc.collect(1)
    finally:
        gc.callbacks.remove(log)
    log.write(str(path))
    rows = read_gclog(path)
    assert [r["gen"] for r in rows][-2:] == [2, 1]
    assert all(r["wall_ms"] >= 0 and r["cpu_ms"] >= 0 for r in rows)
    assert rows[-1]["thread"] == "MainThread" and rows[-2]["t"] <= rows[-1]["t"]
    assert read_gclog(tmp_path / "none.jsonl") == []


def test_profiled_no_gc_freeze_leaves_the_heap_to_the_collector(tmp_path):
    import subprocess
    import sys
    code = ("import gc\nfrom testkit.bench import profiled\nfrom companion.mission.heap import HeapFreeze\n"
            "try:\n    profiled.main(['--no-gc-freeze', '--gclog', %r, '--help'])\nexcept SystemExit:\n    pass\n"
            "h = HeapFreeze()\nh.freeze()\nprint(gc.get_freeze_count())\n") % str(tmp_path / "gc.jsonl")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout
    assert out.strip().splitlines()[-1] == "0"
    assert (tmp_path / "gc.jsonl").is_file()   # written at exit, even after --help
