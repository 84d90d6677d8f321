"""Fly a fleet on this machine (issue 18): N ``sitl-stub`` processes and N ``companion run
--fleet`` processes talking over Zenoh on loopback TCP, then the fleet report.

Each member k (1..N) gets its own stub (lockstep, ``speed`` x real time cap; a free UDP port,
or PX4 SITL instance ports ``14580+k-1`` / ``14540+k-1`` with ``instance_ports``), its own
fleet file (``vehicle-k/fleet.yaml``: vehicle id, a Zenoh listen endpoint on a free TCP port,
connect endpoints to the members before it, a key prefix of its own run) and log folder
``vehicle-k/``. All members share one home (the stubs' origins), so their local NED frames are
the fleet's; they survey from starts 3 m apart in altitude layers ``fleet.altitude_layer_m``
apart. ``kill={k: seconds}`` kills member k's companion that many wall seconds after its
survey began (``[phase] survey``).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from testkit.launch import CompanionProcess, StubProcess, script

__all__ = ["fly_fleet", "free_tcp_port"]


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _starts(start, n, bounds, spacing=3.0):
    s = np.asarray(start, dtype=float)
    offs = (np.arange(n) - (n - 1) / 2.0) * spacing
    pts = np.stack([np.full(n, s[0]), np.clip(s[1] + offs, bounds[2], bounds[3])], -1)
    return pts


def fly_fleet(n: int, out: str | Path, source: list[str], *, start=(0.0, 0.0), bounds=(-1e9, 1e9, -1e9, 1e9),
              duration_s: float = 40.0, speed: float = 5.0, instance_ports: bool = False, kill: dict | None = None,
              extra_fleet: dict | None = None, timeout_s: float = 300.0) -> dict:
    """Fly the fleet (module docstring) on ``source`` (``["--map", FILE]`` or ``["--scenario",
    FILE]``); returns {"exit": {k: code}, "dirs": {k: Path}, "wall_s": s}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ports = [free_tcp_port() for _ in range(n)]
    prefix = f"companion/fleet/run{os.getpid()}x{time.monotonic_ns()}"
    starts = _starts(start, n, bounds)
    kill = dict(kill or {})
    dirs, codes = {}, {}
    t0 = time.monotonic()
    with ExitStack() as stack:
        procs = {}
        for k in range(1, n + 1):
            d = out / f"vehicle-{k}"
            d.mkdir(parents=True, exist_ok=True)
            dirs[k] = d
            fleet = {"vehicle_id": k, "key_prefix": prefix, "listen": [f"tcp/127.0.0.1:{ports[k - 1]}"],
                     "connect": [f"tcp/127.0.0.1:{p}" for p in ports[: k - 1]], "publish_rate_hz": 10.0}
            fleet.update(extra_fleet or {})
            (d / "fleet.yaml").write_text(json.dumps(fleet))  # JSON is YAML
            extra = ["--instance", str(k - 1)] if instance_ports else []
            if instance_ports:
                stub = StubProcess(speed, True, output=d / "stub.out")
                stub.cmd = script("sitl-stub") + ["--instance", str(k - 1), "--speed", f"{speed:g}", "--lockstep"]
                url = f"udp://:{14540 + k - 1}"
            else:
                stub = StubProcess(speed, True, extra, output=d / "stub.out")
                url = stub.companion_url
            stack.enter_context(stub)
            args = ["--url", url, *source, "--start", f"{starts[k - 1][0]:g},{starts[k - 1][1]:g}",
                    "--duration", f"{duration_s:g}", "--fleet", str(d / "fleet.yaml"), "--log-dir", str(d)]
            procs[k] = stack.enter_context(CompanionProcess(args))
        for k, seconds in kill.items():
            if procs[k].wait_for_line("[phase] survey", timeout_s) is not None:
                time.sleep(seconds)
                procs[k].send_signal(signal.SIGKILL)
        for k, p in procs.items():
            codes[k] = p.wait(max(1.0, timeout_s - (time.monotonic() - t0)))
            (dirs[k] / "companion.out").write_text(p.stdout + "\n--- stderr ---\n" + p.stderr)
    return {"exit": codes, "dirs": dirs, "wall_s": time.monotonic() - t0}
