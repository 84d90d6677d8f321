"""Launching ``sitl-stub`` and ``companion run`` as processes, as a user would.

Used by ``companion demo``, ``companion bench e2e`` and the end-to-end tests. The stub listens
on a free UDP port of the loopback (``--url udp://127.0.0.1:PORT``) and answers wherever the
companion's frames come from, like PX4; the companion sends to it (``udpout://``). Nothing
here listens on a fixed port, so runs can go side by side.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["free_udp_port", "script", "StubProcess", "CompanionProcess", "FlightRun", "fly_scenario"]


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port nobody uses right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def script(name: str) -> list[str]:
    """The command line of one of this package's console scripts (``companion``, ``sitl-stub``).

    Prefers the script installed beside the running interpreter (the venv's), then PATH, then
    ``python -m`` of its module.
    """
    beside = Path(sys.executable).with_name(name)
    if beside.is_file() and os.access(beside, os.X_OK):
        return [str(beside)]
    found = shutil.which(name)
    if found:
        return [found]
    module = {"companion": "companion.cli", "sitl-stub": "sitl_stub.cli"}[name]
    return [sys.executable, "-m", module]


class StubProcess:
    """``sitl-stub`` in a child process on a free port (context manager; stops on exit)."""

    def __init__(self, speed: float = 50.0, lockstep: bool = True, extra: list[str] | None = None,
                 log_file: Path | None = None, output: Path | None = None):
        self.port = free_udp_port()
        self.url = f"udp://127.0.0.1:{self.port}"
        self.companion_url = f"udpout://127.0.0.1:{self.port}"
        cmd = script("sitl-stub") + ["--url", self.url, "--speed", f"{speed:g}"]
        if lockstep:
            cmd.append("--lockstep")
        if log_file is not None:
            cmd += ["--log", str(log_file)]
        cmd += extra or []
        self.cmd = cmd
        self.output = output
        self.proc: subprocess.Popen | None = None
        self._out = None

    def __enter__(self) -> "StubProcess":
        self._out = open(self.output, "w") if self.output else subprocess.DEVNULL
        self.proc = subprocess.Popen(self.cmd, stdout=self._out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        time.sleep(0.3)  # let it bind before the companion talks
        if self.proc.poll() is not None:
            raise RuntimeError(f"sitl-stub exited at once with status {self.proc.returncode}: {' '.join(self.cmd)}")
        return self

    def stop(self) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self._out not in (None, subprocess.DEVNULL):
            self._out.close()
        return self.proc.returncode

    def __exit__(self, *exc) -> None:
        self.stop()


class CompanionProcess:
    """``companion run ARGS`` in a child process whose output lines are collected as they come.

    A reader thread per pipe keeps ``lines`` (``(time.time(), line)`` of stdout) and
    ``stderr_lines``; ``wait_for_line(text, timeout)`` blocks until a stdout line containing
    ``text`` arrived (the arrival time) or the process ended or the timeout passed (None), so a
    test can act on a phase ("[phase] survey") without sleeping. ``kill()``, ``send_signal``,
    ``wait`` as on ``Popen``.
    """

    def __init__(self, args: list[str]):
        self.cmd = script("companion") + ["run"] + list(args)
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     stdin=subprocess.DEVNULL, text=True, bufsize=1)
        self.started = time.time()
        self.lines: list[tuple[float, str]] = []
        self.stderr_lines: list[str] = []
        self._cond = threading.Condition()
        self._readers = [threading.Thread(target=self._read, args=(self.proc.stdout, self.lines, True), daemon=True),
                         threading.Thread(target=self._read, args=(self.proc.stderr, self.stderr_lines, False), daemon=True)]
        for r in self._readers:
            r.start()

    def _read(self, pipe, out: list, stamped: bool) -> None:
        for line in pipe:
            with self._cond:
                out.append((time.time(), line.rstrip("\n")) if stamped else line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    def wait_for_line(self, text: str, timeout_s: float) -> float | None:
        """Arrival time of the first stdout line containing ``text`` (None: not within the timeout
        or the process ended without it)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for t, line in self.lines:
                    if text in line:
                        return t
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (self.proc.poll() is not None and not self._readers[0].is_alive()):
                    return None
                self._cond.wait(min(remaining, 0.5))

    def wait(self, timeout_s: float) -> int:
        """Wait for the exit (kill -9 after ``timeout_s``); returns the exit status."""
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for r in self._readers:
            r.join(5.0)
        return self.proc.returncode

    def send_signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)

    def kill(self) -> None:
        """SIGKILL (kill -9): the companion gets no chance to land the vehicle."""
        self.send_signal(signal.SIGKILL)

    @property
    def stdout(self) -> str:
        return "\n".join(line for _, line in self.lines)

    @property
    def stderr(self) -> str:
        return "\n".join(self.stderr_lines)

    def __enter__(self) -> "CompanionProcess":
        return self

    def __exit__(self, *exc) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.wait(10.0)


@dataclass
class FlightRun:
    """Outcome of one ``companion run`` against a stub."""

    returncode: int
    report: dict | None
    log_dir: Path
    wall_time_s: float
    stdout: str
    stderr: str
    stub_output: str = ""
    extra: dict = field(default_factory=dict)


def fly_scenario(
    scenario: str | Path,
    log_dir: str | Path,
    *,
    backend: str = "pymavlink",
    speed: float = 50.0,
    lockstep: bool = True,
    companion_args: list[str] | None = None,
    stub_args: list[str] | None = None,
    timeout_s: float = 300.0,
) -> FlightRun:
    """Start a stub, fly ``scenario`` with ``companion run`` through it, stop the stub."""
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    stub_out = log_dir / "stub.out"
    with StubProcess(speed, lockstep, stub_args, log_file=log_dir / "ground_truth.npz", output=stub_out) as stub:
        cmd = script("companion") + [
            "run", "--url", stub.companion_url, "--scenario", str(scenario), "--log-dir", str(log_dir),
            "--backend", backend,
        ] + (companion_args or [])
        t0 = time.monotonic()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, stdin=subprocess.DEVNULL)
        wall = time.monotonic() - t0
    report_path = log_dir / "report.json"
    report = json.loads(report_path.read_text()) if report_path.is_file() else None
    return FlightRun(proc.returncode, report, log_dir, wall, proc.stdout, proc.stderr, stub_out.read_text() if stub_out.is_file() else "")
