"""Keeping a process to a fraction of one core (``companion bench latency --cpu-fraction``).

Two models (``--cpu-model``): ``duty``, the process gets ``fraction`` of every 20 ms of wall
time whether it needs it or not (cgroup v2 ``cpu.max`` when writable, else a SIGSTOP/SIGCONT
duty cycle): a core that stops for 18 ms of every 20; ``slow``, every burst of the process's
CPU is stretched to ``1 / fraction`` of its length (its CPU use is read every millisecond; once
``u`` of at least ``min_burst_s`` has gathered it is stopped for ``u * (1 / fraction - 1)``,
at most ``max_hold_s`` at a time, the rest carried to the next stops; idle time costs nothing): a core ``1 / fraction`` times slower, the issue's Pi-class
computer, to a few milliseconds. Every stop and continue wakes each of the process's threads
in the kernel (~10 of them here), so fewer, longer stops cost it less CPU a slow core would not.

The SIGSTOP loops run in a process of their own (``python -m testkit.bench.cpu_limit``: no
interpreter lock shared with the bench's samplers) that asks for real-time scheduling
(``SCHED_FIFO``; it sleeps all but a few microseconds of each period), so that a loaded machine
does not make it late: a late check lets the process run free on both cores and then repays
that in one long stop. ``late_s`` is the longest a sleep of the loop overran; ``realtime``
whether the scheduler granted it.
"""

from __future__ import annotations

import argparse
import ctypes
import ctypes.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from companion.errors import InputError

__all__ = ["CpuLimit", "MODELS", "process_cpu_clock", "repay", "stop_for"]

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


def repay(debt_s: float, fraction: float, max_hold_s: float) -> tuple[float, float]:
    """The next stop for ``debt_s`` of CPU used (``stop_for``), at most ``max_hold_s``, and the
    CPU left to repay after it: a late check that let the process run free is repaid a stop
    at a time, with the process running a check's length between them, not in one long stop."""
    hold = stop_for(debt_s, fraction)
    if hold <= max_hold_s:
        return hold, 0.0
    return max_hold_s, debt_s * (1.0 - max_hold_s / hold)


class CpuLimit:
    """Keep ``pid`` to ``fraction`` of one core. ``model="duty"``: cgroup v2 ``cpu.max`` when
    ``cgroup_root`` is a writable v2 hierarchy with the cpu controller, else a SIGSTOP/SIGCONT
    duty cycle of ``period_s``; ``model="slow"``: each ``quantum_s`` of wall time the process's
    CPU use is read, and once ``u >= min_burst_s`` has gathered the process is stopped for
    ``u * (1 / fraction - 1)``, at most ``max_hold_s`` at a time (a slower core). ``method`` says which ran; after ``stop()``,
    ``stops``, ``stopped_s`` (total time held stopped), ``late_s`` and ``realtime`` say how."""

    def __init__(self, pid: int, fraction: float, cgroup_root: Path = Path("/sys/fs/cgroup"),
                 period_s: float = 0.02, model: str = "duty", quantum_s: float = 0.001,
                 min_burst_s: float = 0.0005, max_hold_s: float = 0.02) -> None:
        if not 0.0 < fraction <= 1.0:
            raise InputError(f"--cpu-fraction must be in (0, 1], got {fraction}")
        if model not in MODELS:
            raise InputError(f"--cpu-model must be one of {', '.join(MODELS)}, got {model!r}")
        self.pid, self.fraction = pid, fraction
        self.stops, self.stopped_s, self.late_s, self.realtime = 0, 0.0, 0.0, False
        self._group: Path | None = None
        self._child: subprocess.Popen | None = None
        if model == "slow":
            process_cpu_clock(pid)   # refused here (no such process) rather than in the child
            self.method = (f"slow core: CPU bursts stretched x{1.0 / fraction:.3g} (checked every "
                           f"{quantum_s * 1e3:g} ms, stopped from {min_burst_s * 1e3:g} ms of CPU, "
                           f"for at most {max_hold_s * 1e3:g} ms at a time)")
            self._spawn(["--slow", str(quantum_s), str(min_burst_s), str(max_hold_s)])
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
        self._spawn(["--duty", str(period_s)])

    def _spawn(self, args: list[str]) -> None:
        self._child = subprocess.Popen([sys.executable, "-m", "testkit.bench.cpu_limit", str(self.pid),
                                        repr(self.fraction), *args], stdout=subprocess.PIPE, text=True)

    def stop(self) -> None:
        """Lift the limit (the process runs freely again; the cgroup is removed once empty)."""
        if self._child is not None:
            if self._child.poll() is None:
                self._child.send_signal(signal.SIGTERM)
            out, _ = self._child.communicate(timeout=10.0)
            try:
                stats = json.loads(out.strip().splitlines()[-1])
                self.stops, self.stopped_s = stats["stops"], stats["stopped_s"]
                self.late_s, self.realtime = stats["late_s"], stats["realtime"]
            except (IndexError, ValueError, KeyError):
                pass
            self._child = None
        if self._group is not None:
            try:
                self._group.rmdir()
            except OSError:
                pass  # still has the process: removed with it by the system admin's tools


class _Loop:
    """The SIGSTOP/SIGCONT loops, run in the limiter's own process until SIGTERM."""

    def __init__(self, pid: int, fraction: float) -> None:
        self.pid, self.fraction = pid, fraction
        self.stops, self.stopped_s, self.late_s, self.realtime = 0, 0.0, 0.0, False
        self.running = True
        signal.signal(signal.SIGTERM, self._end)
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
            self.realtime = True
        except (OSError, AttributeError):
            pass   # not permitted: the checks may be late under load (late_s says how late)

    def _end(self, *_args) -> None:
        self.running = False

    def _sleep(self, s: float) -> None:
        t0 = time.monotonic()
        time.sleep(s)
        self.late_s = max(self.late_s, time.monotonic() - t0 - s)

    def _hold(self, s: float) -> None:
        os.kill(self.pid, signal.SIGSTOP)
        t0 = time.monotonic()
        self.stops += 1
        try:
            self._sleep(s)
        finally:
            os.kill(self.pid, signal.SIGCONT)
            self.stopped_s += time.monotonic() - t0

    def duty(self, period_s: float) -> None:
        on = self.fraction * period_s
        while self.running:
            self._sleep(on)
            if self.running:
                self._hold(period_s - on)

    def slow(self, quantum_s: float, min_burst_s: float, max_hold_s: float) -> None:
        clock = process_cpu_clock(self.pid)
        last, debt = time.clock_gettime_ns(clock), 0.0
        while self.running:
            self._sleep(quantum_s)
            now = time.clock_gettime_ns(clock)
            debt, last = debt + (now - last) * 1e-9, now
            if debt < min_burst_s:
                continue          # gathering: the next check adds to it
            hold, debt = repay(debt, self.fraction, max_hold_s)
            if hold > 0.0 and self.running:
                self._hold(hold)
            last = time.clock_gettime_ns(clock)

    def stats(self) -> str:
        return json.dumps({"stops": self.stops, "stopped_s": self.stopped_s, "late_s": self.late_s,
                           "realtime": self.realtime})


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m testkit.bench.cpu_limit")
    ap.add_argument("pid", type=int)
    ap.add_argument("fraction", type=float)
    ap.add_argument("--duty", type=float, metavar="PERIOD_S")
    ap.add_argument("--slow", type=float, nargs=3, metavar=("QUANTUM_S", "MIN_BURST_S", "MAX_HOLD_S"))
    args = ap.parse_args(argv)
    loop = _Loop(args.pid, args.fraction)
    try:
        if args.slow:
            loop.slow(*args.slow)
        else:
            loop.duty(args.duty)
    except (ProcessLookupError, OSError):
        pass   # the process is gone
    finally:
        try:
            os.kill(args.pid, signal.SIGCONT)
        except ProcessLookupError:
            pass
    print(loop.stats(), flush=True)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
