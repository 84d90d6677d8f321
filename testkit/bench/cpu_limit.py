"""Keeping a process to a fraction of one core (``companion bench latency --cpu-fraction``)."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

from companion.errors import InputError

__all__ = ["CpuLimit"]


class CpuLimit:
    """Keep ``pid`` to ``fraction`` of one core: cgroup v2 ``cpu.max`` when ``cgroup_root`` is a
    writable v2 hierarchy with the cpu controller, else a SIGSTOP/SIGCONT duty cycle."""

    def __init__(self, pid: int, fraction: float, cgroup_root: Path = Path("/sys/fs/cgroup"),
                 period_s: float = 0.02) -> None:
        if not 0.0 < fraction <= 1.0:
            raise InputError(f"--cpu-fraction must be in (0, 1], got {fraction}")
        self.pid, self.fraction, self.period_s = pid, fraction, period_s
        self._group: Path | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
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

    def _duty(self) -> None:
        on = self.fraction * self.period_s
        try:
            while not self._stop.is_set():
                os.kill(self.pid, signal.SIGCONT)
                time.sleep(on)
                if self._stop.is_set():
                    break
                os.kill(self.pid, signal.SIGSTOP)
                time.sleep(self.period_s - on)
        except ProcessLookupError:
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
