"""Sampling a process from outside (``companion bench latency``): CPU of the process, of its main
thread and of each named thread, and ``VmRSS``, from ``/proc``, every few milliseconds."""

from __future__ import annotations

import math
import os
import threading
import time
from pathlib import Path

import numpy as np

__all__ = ["ProcSampler", "interp", "rss_peak", "MAIN_NAME"]

MAIN_NAME = "event-loop"  # what ``testkit.bench.profiled`` names the main thread

_TCK = os.sysconf("SC_CLK_TCK")


def _cpu_s(stat_path: str) -> float:
    text = Path(stat_path).read_text()
    f = text[text.rindex(")") + 2:].split()
    return (int(f[11]) + int(f[12])) / _TCK      # utime, stime (fields 14, 15)


def _rss_bytes(pid: int) -> float:
    rss = [ln for ln in Path(f"/proc/{pid}/status").read_text().splitlines() if ln.startswith("VmRSS:")]
    return float(rss[0].split()[1]) * 1024.0 if rss else math.nan


class ProcSampler:
    """Samples (monotonic s, process CPU s, main-thread CPU s, RSS bytes) of ``pid`` in a thread;
    ``threads=True`` also the CPU s of each thread by its OS name (``threads_at``)."""

    def __init__(self, pid: int, period_s: float = 0.01, threads: bool = False) -> None:
        self.pid, self.period_s, self.threads = pid, period_s, threads
        self.rows: list[tuple[float, float, float, float]] = []
        self.by_thread: list[dict[str, float]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-latency-sampler", daemon=True)
        self._thread.start()

    def _tasks(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for task in Path(f"/proc/{self.pid}/task").iterdir():
            try:
                name = (task / "comm").read_text().strip()
                if task.name != str(self.pid) and name == MAIN_NAME:
                    name = "native"   # a C/C++ thread (MAVSDK's core) inherits its creator's name
                out[name] = out.get(name, 0.0) + _cpu_s(str(task / "stat"))
            except (OSError, ValueError, IndexError):
                continue  # the thread ended between listing and reading
        return out

    def _run(self) -> None:
        proc, main = f"/proc/{self.pid}/stat", f"/proc/{self.pid}/task/{self.pid}/stat"
        while not self._stop.is_set():
            try:
                self.rows.append((time.monotonic(), _cpu_s(proc), _cpu_s(main), _rss_bytes(self.pid)))
                if self.threads:
                    self.by_thread.append(self._tasks())
            except (OSError, ValueError, IndexError):
                return  # the process is gone
            self._stop.wait(self.period_s)

    def stop(self) -> np.ndarray:
        self._stop.set()
        self._thread.join()
        return np.array(self.rows, dtype=float).reshape(-1, 4)

    def threads_at(self, a: float, b: float, ticks: int) -> dict[str, float]:
        """µs of CPU per tick of each named thread between monotonic ``a`` and ``b``."""
        t = np.array([r[0] for r in self.rows[:len(self.by_thread)]])
        names = sorted({n for d in self.by_thread for n in d})
        out = {}
        for name in names:
            last, col = 0.0, []
            for d in self.by_thread:
                last = d.get(name, last)   # a thread not started yet: 0; ended: its last figure
                col.append(last)
            out[name] = (np.interp(b, t, col) - np.interp(a, t, col)) / max(ticks, 1) * 1e6
        return out


def interp(rows: np.ndarray, col: int, t: float) -> float:
    return float(np.interp(t, rows[:, 0], rows[:, col])) if len(rows) else math.nan


def rss_peak(rows: np.ndarray, t0: float, t1: float) -> float:
    """The highest RSS sampled in [t0, t1] (interpolated at the middle if none falls there)."""
    inside = rows[(rows[:, 0] >= t0) & (rows[:, 0] <= t1), 3] if len(rows) else rows
    return float(inside.max()) if len(inside) else interp(rows, 3, 0.5 * (t0 + t1))
