"""The pieces of `companion bench latency`: CPU limits, /proc sampling, .tlog replay, goals."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from testkit.bench.latency import CpuLimit, ProcSampler, goal_lines, receive_us_per_pose, tlog_frames
from testkit.bench.cpu_limit import process_cpu_clock, repay, stop_for
from testkit.bench.proc_sampler import _cpu_s, rss_peak

_BUSY = [sys.executable, "-c", "while True: pass"]


def _state(pid: int) -> str:
    text = open(f"/proc/{pid}/stat").read()
    return text[text.rindex(")") + 2]


def _wait_stopped(pid: int, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while _state(pid) != "T" and time.monotonic() < deadline:
        time.sleep(0.001)


def test_cgroup_v2_is_used_when_writable(tmp_path):
    (tmp_path / "cgroup.controllers").write_text("cpuset cpu io memory\n")
    proc = subprocess.Popen(["sleep", "5"])
    try:
        limit = CpuLimit(proc.pid, 0.1, cgroup_root=tmp_path)
        group = tmp_path / f"bench-latency-{proc.pid}"
        assert limit.method.startswith("cgroup v2")
        assert (group / "cpu.max").read_text() == "10000 100000"
        assert (group / "cgroup.procs").read_text() == str(proc.pid)
        assert (tmp_path / "cgroup.subtree_control").read_text() == "+cpu"
        limit.stop()
    finally:
        proc.kill()
        proc.wait()


def test_without_cgroup_v2_a_duty_cycle_limits_the_cpu_and_leaves_it_running(tmp_path):
    proc = subprocess.Popen(_BUSY)
    try:
        limit = CpuLimit(proc.pid, 0.2, cgroup_root=tmp_path)  # no cgroup.controllers there
        assert limit.method.startswith("SIGSTOP/SIGCONT")
        c0, t0 = _cpu_s(f"/proc/{proc.pid}/stat"), time.monotonic()
        time.sleep(1.5)
        used = _cpu_s(f"/proc/{proc.pid}/stat") - c0
        wall = time.monotonic() - t0
        limit.stop()
        # limited: a free busy loop takes the whole core; the duty cycle's share is 0.2, but the
        # stopping thread itself can be late on a loaded machine, so only "well below a core"
        assert used <= 0.7 * wall
        time.sleep(0.05)
        assert _state(proc.pid) != "T"              # continued, not left stopped
    finally:
        proc.kill()
        proc.wait()


def test_slow_core_stretches_a_busy_process_and_costs_an_idle_one_nothing():
    proc = subprocess.Popen(_BUSY)
    idle = subprocess.Popen(["sleep", "5"])
    try:
        clock = process_cpu_clock(proc.pid)
        limit = CpuLimit(proc.pid, 0.2, model="slow")
        quiet = CpuLimit(idle.pid, 0.2, model="slow")
        assert limit.method.startswith("slow core") and "x5" in limit.method
        _wait_stopped(proc.pid)                     # the limiting process has started
        c0, t0 = time.clock_gettime_ns(clock), time.monotonic()
        time.sleep(1.5)
        used = (time.clock_gettime_ns(clock) - c0) * 1e-9
        wall = time.monotonic() - t0
        limit.stop()
        quiet.stop()
        assert used <= 0.5 * wall                  # a free busy loop takes the whole core
        assert limit.stopped_s >= 0.5 * wall        # stopped most of the time
        assert quiet.stopped_s < 0.05 and quiet.stops == 0   # a sleeping process is never held
        assert limit.stops >= 10 and limit.late_s >= 0.0 and isinstance(limit.realtime, bool)
        time.sleep(0.05)
        assert _state(proc.pid) != "T"
    finally:
        for p in (proc, idle):
            p.kill()
            p.wait()


def test_slow_core_holds_four_times_the_cpu_used_at_a_fifth():
    assert stop_for(0.001, 0.2) == pytest.approx(0.004)
    assert stop_for(0.0, 0.1) == 0.0
    assert stop_for(0.002, 1.0) == 0.0


def test_a_large_debt_is_repaid_a_capped_stop_at_a_time():
    assert repay(0.001, 0.1, 0.02) == (pytest.approx(0.009), 0.0)
    hold, left = repay(0.010, 0.1, 0.02)          # 90 ms owed: 20 ms now, the rest later
    assert hold == 0.02 and left == pytest.approx(0.010 * (1 - 0.02 / 0.09))
    total, debt = 0.0, 0.010
    while debt > 0.0:
        hold, debt = repay(debt, 0.1, 0.02)
        total += hold
    assert total == pytest.approx(0.09)           # the same stop in all, in pieces


def test_bad_fraction_is_refused():
    from companion.errors import InputError
    with pytest.raises(InputError, match="cpu-fraction"):
        CpuLimit(1, 0.0)
    with pytest.raises(InputError, match="cpu-model"):
        CpuLimit(1, 0.5, model="fast")


def test_sampler_reads_cpu_and_rss_of_a_child():
    proc = subprocess.Popen(_BUSY)
    try:
        sampler = ProcSampler(proc.pid, period_s=0.01)
        time.sleep(0.5)
        rows = sampler.stop()
    finally:
        proc.kill()
        proc.wait()
    assert rows.shape[1] == 4 and len(rows) >= 5
    assert (rows[:, 3] > 0).all() and rows[-1, 3] > 1e6   # a Python process holds megabytes
    assert rows[-1, 1] >= rows[0, 1] and rows[-1, 2] >= rows[0, 2]
    assert rows[-1, 1] > 0.0                        # a busy loop used some CPU


def test_tlog_replay_keeps_autopilot_frames_and_counts_per_pose(tmp_path):
    ap, comp = M.MAVLink(None, 1, 1), M.MAVLink(None, 1, 191)
    msgs = []
    for i in range(10):
        msgs.append(M.MAVLink_attitude_quaternion_message(i * 20, 1, 0, 0, 0, 0, 0, 0).pack(ap))
        msgs.append(M.MAVLink_local_position_ned_message(i * 20, 0, 0, -1, 0, 0, 0).pack(ap))
        msgs.append(M.MAVLink_sys_status_message(0, 0, 0, 500, 12000, -1, 80, 0, 0, 0, 0, 0, 0).pack(ap))
        msgs.append(M.MAVLink_set_attitude_target_message(i * 20, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5)
                    .pack(comp))
    path = tmp_path / "flight.tlog"
    path.write_bytes(b"".join(struct.pack(">Q", 1_000_000 + i) + m for i, m in enumerate(msgs)))
    frames = tlog_frames(path)
    assert len(frames) == 30 and all(f[6] == 1 for f in frames)
    for fast in (False, True):
        us = receive_us_per_pose(frames, fast, repeat=1)
        assert math.isfinite(us) and us > 0.0
    assert math.isnan(receive_us_per_pose(frames[:1], False))   # no pose in it


def _row(case, backend, **kw):
    return {"case": case, "backend": backend, **kw}


def test_goal_lines_name_the_worst_row_and_say_met_or_missed():
    rows = [_row("thesis", "pymavlink", gap_p99_9=1.0, gap_max=2.0, survey_gap_max=1.0, cpu_tick_us=80.0, rtf=120.0, rss_drift=0.02),
            _row("thesis", "mavsdk", gap_p99_9=1.2, gap_max=4.0, survey_gap_max=1.5, cpu_tick_us=200.0, rtf=90.0, rss_drift=-0.15),
            _row("cpu0.1", "pymavlink", gap_p99_9=2.5, gap_max=2.9, cpu_tick_us=500.0, rtf=1.0, rss_drift=0.0)]
    lines = goal_lines(rows)
    text = "\n".join(lines)
    assert "p99.9, pose periods: 2.5 " in text and "[cpu0.1/pymavlink]" in lines[0] and "MISSED" in lines[0]
    assert "max, pose periods: 4 " in lines[1] and "MISSED" in lines[1]
    assert "over the survey, pose periods: 1.5 " in lines[2] and "met" in lines[2]
    assert "pymavlink, us: 80 " in lines[3] and lines[3].endswith("[thesis/pymavlink]") and "met" in lines[3]
    assert "MAVSDK / pymavlink: 2.5 " in lines[4] and "MISSED" in lines[4]
    assert "thesis scenario: 90 " in lines[5] and "MISSED" in lines[5]
    assert "0.15" in lines[6] and "[thesis/mavsdk]" in lines[6] and "MISSED" in lines[6]


def test_rss_peak_is_the_window_maximum():
    rows = np.array([[t, 0.0, 0.0, 100.0 + (30.0 if k % 3 == 0 else 0.0)] for k, t in enumerate(np.arange(0, 10, 0.5))])
    assert rss_peak(rows, 2.0, 4.0) == 130.0          # a sample at 3.0 s holds the peak
    assert rss_peak(rows, 1.1, 1.4) == 115.0          # none inside: interpolated at 1.25 s (100 -> 130)
