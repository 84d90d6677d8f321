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
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["free_udp_port", "script", "StubProcess", "FlightRun", "fly_scenario"]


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
