"""Keeping a process to a fraction of one core (``companion bench latency --cpu-fraction``).

Two models (``--cpu-model``): ``duty``, the process gets ``fraction`` of every 20 ms of wall
time whether it needs it or not (cgroup v2 ``cpu.max`` when writable, else a SIGSTOP/SIGCONT
duty cycle): a core that stops for 18 ms of every 20; ``slow``, every burst of the process's
CPU is stretched to ``1 / fraction`` of its length (its CPU use is read every millisecond; once ``u`` of at least
``min_burst_s`` has gathered it is stopped for ``u * (1 / fraction - 1)``; idle time costs
nothing): a core ``1 / fraction`` times slower, the issue's Pi-class computer, to a few
milliseconds. Every stop and continue wakes each of the process's threads in the kernel
(~10 of them here), so fewer, longer stops cost it less CPU that a slow core would not.

The limiting thread asks for real-time scheduling (``SCHED_FIFO``; it sleeps all but a few
microseconds of each period) so that a loaded machine does not make it late: a late check lets
the process run free on both cores and then repays that in one long stop (``late_s`` is the
longest wait between two checks or a duty step past its time; ``realtime`` says whether the
scheduler granted it).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import threading
import time
from pathlib import Path

from companion.errors import InputError

__all__ = ["CpuLimit", "MODELS", "process_cpu_clock"]

MODELS = ("duty", "slow")


def process_cpu_clock(pid: int) -> int:
    """The CPU-time clock id of process ``pid`` (``clock_getcpuclockid``; read it with
    ``time.clock_gettime_ns``): every thread's user and system time, to the nanosecond."""
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    clock = ctypes.c_int()
    err = libc.clock_getcpuclockid(pid, ctypes.byref(clock))
    if err:
        raise ProcessLookupError(f"clock_getcpuclockid({pid}): {os.strerror(err)}")
    return clock.value


def stop_for(used_s: float, fraction: float) -> float:
    """How long a process that used ``used_s`` of CPU is stopped so that the burst takes
    ``used_s / fraction`` of wall time (the ``slow`` model)."""
    return used_s * (1.0 / fraction - 1.0)


class CpuLimit:
    """Keep ``pid`` to ``fraction`` of one core. ``model="duty"``: cgroup v2 ``cpu.max`` when
    ``cgroup_root`` is a writable v2 hierarchy with the cpu controller, else a SIGSTOP/SIGCONT
    duty cycle of ``period_s``; ``model="slow"``: each ``quantum_s`` of wall time the process's
    CPU use is read, and once ``u >= min_burst_s`` has gathered the process is stopped for
    ``u * (1 / fraction - 1)`` (a slower core). ``method`` says which ran; ``stopped_s`` is the total time it was held stopped."""

    def __init__(self, pid: int, fraction: float, cgroup_root: Path = Path("/sys/fs/cgroup"),
                 period_s: float = 0.02, model: str = "duty", quantum_s: float = 0.001,
                 min_burst_s: float = 0.0005) -> None:
        if not 0.0 < fraction <= 1.0:
            raise InputError(f"--cpu-fraction must be in (0, 1], got {fraction}")
        if model not in MODELS:
            raise InputError(f"--cpu-model must be one of {', '.join(MODELS)}, got {model!r}")
        self.pid, self.fraction, self.period_s, self.quantum_s = pid, fraction, period_s, quantum_s
        self.stopped_s = 0.0
        self.stops = 0
        self.late_s = 0.0
        self.realtime = False
        self.min_burst_s = min_burst_s
        self._group: Path | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if model == "slow":
            self._clock = process_cpu_clock(pid)
            self.method = (f"slow core: CPU bursts stretched x{1.0 / fraction:.3g} "
                           f"(checked every {quantum_s * 1e3:g} ms, stopped from {min_burst_s * 1e3:g} ms of CPU)")
            self._thread = threading.Thread(target=self._slow, name="bench-latency-slow", daemon=True)
            self._thread.start()
            return
        controllers = cgroup_root / "cgroup.controllers"
        if controllers.is_file() and "cpu" in controllers.read_text().split() \
                and os.access(cgroup_root, os.W_OK):
            try:
                (cgroup_root / "cgroup.subtree_control").write_text("+cpu")
                group = cgroup_root / f"bench-latency-{pid}"
                group.mkdir(exist_ok=True)
                (group / "cpu.max").write_text(f"{int(fraction * 100_000)} 100000")
                (group / "cgroup.procs").write_text(str(pid))
                self._group, self.method = group, f"cgroup v2 cpu.max {int(fraction * 100_000)}/100000"
                return
            except OSError:
                pass
        self.method = f"SIGSTOP/SIGCONT duty cycle {fraction * period_s * 1e3:.0f}/{period_s * 1e3:.0f} ms"
        self._thread = threading.Thread(target=self._duty, name="bench-latency-duty", daemon=True)
        self._thread.start()

    def _realtime(self) -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))   # this thread only
            self.realtime = True
        except (OSError, AttributeError):
            pass   # not permitted: the checks may be late under load (late_s says how late)

    def _sleep(self, s: float) -> None:
        t0 = time.monotonic()
        time.sleep(s)
        self.late_s = max(self.late_s, time.monotonic() - t0 - s)

    def _duty(self) -> None:
        on = self.fraction * self.period_s
        self._realtime()
        try:
            while not self._stop.is_set():
                os.kill(self.pid, signal.SIGCONT)
                self._sleep(on)
                if self._stop.is_set():
                    break
                os.kill(self.pid, signal.SIGSTOP)
                self.stops += 1
                self._sleep(self.period_s - on)
        except ProcessLookupError:
            return
        finally:
            try:
                os.kill(self.pid, signal.SIGCONT)
            except ProcessLookupError:
                pass

    def _slow(self) -> None:
        self._realtime()
        try:
            last = time.clock_gettime_ns(self._clock)
            while not self._stop.is_set():
                self._sleep(self.quantum_s)
                used = (time.clock_gettime_ns(self._clock) - last) * 1e-9
                if used < self.min_burst_s:
                    continue          # gathering: the next check adds to it
                hold = stop_for(used, self.fraction)
                if hold > 0.0:
                    os.kill(self.pid, signal.SIGSTOP)
                    t0 = time.monotonic()
                    self._stop.wait(hold)
                    os.kill(self.pid, signal.SIGCONT)
                    self.stopped_s += time.monotonic() - t0
                    self.stops += 1
                last = time.clock_gettime_ns(self._clock)
        except (ProcessLookupError, OSError):
            return
        finally:
            try:
                os.kill(self.pid, signal.SIGCONT)
            except ProcessLookupError:
                pass

    def stop(self) -> None:
        """Lift the limit (the process runs freely again; the cgroup is removed once empty)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self._group is not None:
            try:
                self._group.rmdir()
            except OSError:
                pass  # still has the process: removed with it by the system admin's tools
