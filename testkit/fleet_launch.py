"""Fly a fleet on this machine (issue 18): N ``sitl-stub`` processes and N ``companion run
--fleet`` processes talking over Zenoh on loopback TCP, then the fleet report.

Each member k (1..N) gets its own stub (lockstep, ``speed`` x real time cap; a free UDP port,
or PX4 SITL instance ports ``14580+k-1`` / ``14540+k-1`` with ``instance_ports``), its own
fleet file (``vehicle-k/fleet.yaml``: vehicle id, a Zenoh listen endpoint on a free TCP port,
connect endpoints to the members before it, a key prefix of its own run) and log folder
``vehicle-k/``. ``spread`` (m): the members' homes are ``spread`` apart along east, centred on
the shared frame's origin (member k at east ``(k - 1 - (N - 1) / 2) * spread``), as a
multi-vehicle SITL spawns its instances apart: stub k gets ``--home-offset 0,E_k`` (its local
NED origin and its geodetic home move there) and member k the matching ``home_ned`` in its
fleet file; 0 is one common home, the shared frame for all. They survey from starts 3 m apart
(in the shared frame; each member's ``--start`` is given in its own frame) in altitude layers
``fleet.altitude_layer_m`` apart. ``estimator`` (``companion map-publish --estimator`` arguments without ``--flight-log``):
one estimator process for the whole fleet, fed every member's ``vehicle-k/`` log (its home from
the member's fleet file), started before the members and waited for after them (its output in
``estimator.out``). ``kill={k: seconds}`` kills member k's companion that many wall seconds after its
survey began (``[phase] survey``).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from testkit.launch import CompanionProcess, StubProcess, script

__all__ = ["fly_fleet", "free_tcp_port", "spread_homes"]


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _starts(start, n, bounds, spacing=3.0):
    """``n`` starts ``spacing`` apart along east round ``start``, the row shifted (not each start
    clipped: clipped ones ended 1 m apart at the map's edge) to lie within ``bounds``."""
    s = np.asarray(start, dtype=float)
    east = s[1] + (np.arange(n) - (n - 1) / 2.0) * spacing
    if east[-1] - east[0] <= bounds[3] - bounds[2]:
        east = east + max(bounds[2] - east[0], 0.0) - max(east[-1] - bounds[3], 0.0)
    return np.stack([np.full(n, s[0]), np.clip(east, bounds[2], bounds[3])], -1)


def spread_homes(n: int, spread: float) -> np.ndarray:
    """The members' homes (north, east, down) in the shared frame, ``spread`` m apart along east."""
    homes = np.zeros((n, 3))
    homes[:, 1] = (np.arange(n) - (n - 1) / 2.0) * float(spread)
    return homes


def fly_fleet(n: int, out: str | Path, source: list[str], *, start=(0.0, 0.0), bounds=(-1e9, 1e9, -1e9, 1e9),
              duration_s: float = 40.0, speed: float = 5.0, instance_ports: bool = False, kill: dict | None = None,
              extra_fleet: dict | None = None, timeout_s: float = 300.0, spread: float = 0.0,
              estimator: list[str] | None = None) -> dict:
    """Fly the fleet (module docstring) on ``source`` (``["--map", FILE]`` or ``["--scenario",
    FILE]``); returns {"exit": {k: code}, "dirs": {k: Path}, "homes": {k: (n, e, d)}, "wall_s": s}
    (and "estimator": its exit status with ``estimator``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ports = [free_tcp_port() for _ in range(n)]
    prefix = f"companion/fleet/run{os.getpid()}x{time.monotonic_ns()}"
    starts = _starts(start, n, bounds)
    homes = spread_homes(n, spread)
    kill = dict(kill or {})
    dirs, codes, result = {k: out / f"vehicle-{k}" for k in range(1, n + 1)}, {}, {}
    t0 = time.monotonic()
    with ExitStack() as stack:
        procs = {}
        for k in range(1, n + 1):
            d = dirs[k]
            d.mkdir(parents=True, exist_ok=True)
            fleet = {"vehicle_id": k, "key_prefix": prefix, "listen": [f"tcp/127.0.0.1:{ports[k - 1]}"],
                     "connect": [f"tcp/127.0.0.1:{p}" for p in ports[: k - 1]], "publish_rate_hz": 10.0,
                     "home_ned": homes[k - 1].tolist()}
            fleet.update(extra_fleet or {})
            (d / "fleet.yaml").write_text(json.dumps(fleet))  # JSON is YAML
        est = None if estimator is None else stack.enter_context(_estimator(estimator, dirs.values(), out))
        for k in range(1, n + 1):
            d = dirs[k]
            home_arg = ["--home-offset", f"{homes[k - 1][0]:g},{homes[k - 1][1]:g}"] if spread else []
            if instance_ports:
                stub = StubProcess(speed, True, output=d / "stub.out")
                stub.cmd = script("sitl-stub") + ["--instance", str(k - 1), "--speed", f"{speed:g}", "--lockstep", *home_arg]
                url = f"udp://:{14540 + k - 1}"
            else:
                stub = StubProcess(speed, True, home_arg, output=d / "stub.out")
                url = stub.companion_url
            stack.enter_context(stub)
            local = starts[k - 1] - homes[k - 1][:2]  # the member's own frame
            args = ["--url", url, *source, "--start", f"{local[0]:g},{local[1]:g}",
                    "--duration", f"{duration_s:g}", "--fleet", str(d / "fleet.yaml"), "--log-dir", str(d)]
            procs[k] = stack.enter_context(CompanionProcess(args))
        for k, seconds in kill.items():
            if procs[k].wait_for_line("[phase] survey", timeout_s) is not None:
                time.sleep(seconds)
                procs[k].send_signal(signal.SIGKILL)
        for k, p in procs.items():
            codes[k] = p.wait(max(1.0, timeout_s - (time.monotonic() - t0)))
            (dirs[k] / "companion.out").write_text(p.stdout + "\n--- stderr ---\n" + p.stderr)
        if est is not None:
            try:
                result["estimator"] = est.wait(max(1.0, timeout_s - (time.monotonic() - t0)))
            except subprocess.TimeoutExpired:
                est.kill()
                result["estimator"] = est.wait()
    return {**result, "exit": codes, "dirs": dirs, "homes": {k: tuple(homes[k - 1]) for k in dirs}, "wall_s": time.monotonic() - t0}


class _estimator:
    """``companion map-publish --estimator ARGS --flight-log D ...`` in a child process (context
    manager: killed on exit if still running)."""

    def __init__(self, args, log_dirs, out: Path) -> None:
        cmd = script("companion") + ["map-publish", "--estimator", *args]
        for d in log_dirs:
            cmd += ["--flight-log", str(d)]
        self.cmd, self.out = cmd, out / "estimator.out"

    def __enter__(self) -> subprocess.Popen:
        self._file = open(self.out, "w")
        self.proc = subprocess.Popen(self.cmd, stdout=self._file, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        return self.proc

    def __exit__(self, *exc) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._file.close()
