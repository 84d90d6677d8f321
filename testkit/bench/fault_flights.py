"""One flight through link faults, for ``companion bench faults`` and ``tests/faults``.

``fly(...)`` runs ``sitl-stub`` (lockstep) and ``companion run`` as processes with a
``FaultProxy`` between them on the loopback, calls an ``action`` while the companion flies
(``Flight``), watches the vehicle's own telemetry off the link (``VehicleWatch``) and returns a
``FaultRun``: the companion's report, the stub's counters and ground truth (``touchdown``), the
survey's tracking RMSE (``survey_rmse``) and the stub's lockstep lag (``lockstep_lag``). The
settings of the lossy, patient and fuzz flights (``LOSSY_*``, ``PATIENT_STUB``, ``FUZZ_*``) are
here too; the flights of the benchmark and its table are in ``testkit.bench.faults``.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from testkit.faultproxy import FaultProxy, LinkFaults
from testkit.launch import CompanionProcess, StubProcess
from companion.mavlink_io.codec import MavlinkCodec
from companion.scenario import builtin_path

__all__ = ["fly", "Flight", "FaultRun", "VehicleWatch", "survey_rmse", "lockstep_lag", "touchdown",
           "HOLD_STUB", "PATIENT_STUB", "LOSSY_STUB", "LOSSY_COMPANION", "LOSSY_SPEED", "LOSSY_LOCKSTEP",
           "FUZZ_STUB", "FUZZ_SPEED", "STUB_DROPS", "COMPANION_DROPS", "lossy_link"]

#: stub counters that are refused frames (sitl_stub.inbound.DROP_REASONS)
STUB_DROPS = ("malformed", "unknown_message", "foreign_target", "unsigned", "bad_signature",
              "replayed", "stale_stream", "nan_setpoint", "nonunit_quaternion", "bad_setpoint")
#: companion drop reasons that are refused input (not bookkeeping such as pose_overrun)
COMPANION_DROPS = ("garbage", "bad_header", "truncated", "oversized", "unknown_message", "bad_crc",
                   "decode_error", "unsigned", "bad_signature", "replayed", "stale_stream", "other_system",
                   "invalid_position", "invalid_attitude", "out_of_order", "attitude_out_of_order",
                   "odometry_frame", "ack_not_for_us", "time_reset")
_ARMED = 128


# ---------------------------------------------------------------------------- watching the vehicle
class VehicleWatch:
    """The vehicle's own telemetry, read off the link (a ``FaultProxy`` tap, "down" direction):
    armed flag, PX4 custom mode, landed state, NED velocity; ``wait_until(pred, timeout)``."""

    def __init__(self) -> None:
        self._codec = MavlinkCodec(254, 0)
        self.armed: bool | None = None
        self.custom_mode = 0
        self.landed_state: int | None = None
        self.velocity = (0.0, 0.0, 0.0)
        self.time_s = 0.0
        self.ever_armed = False
        self._cond = threading.Condition()

    def tap(self, direction: str, data: bytes) -> None:
        if direction != "down":
            return
        changed = False
        for msg, _ in self._codec.feed(data):
            mid = msg.get_msgId()
            if mid == 0 and msg.autopilot != 8:
                self.armed = bool(msg.base_mode & _ARMED)
                self.ever_armed |= self.armed
                self.custom_mode = msg.custom_mode
                changed = True
            elif mid == 245:
                self.landed_state = msg.landed_state
                changed = True
            elif mid == 32:
                self.velocity = (msg.vx, msg.vy, msg.vz)
                self.time_s = msg.time_boot_ms / 1000.0
                changed = True
        if changed:
            with self._cond:
                self._cond.notify_all()

    @property
    def speed(self) -> float:
        return math.hypot(self.velocity[0], self.velocity[1])

    @property
    def on_ground_disarmed(self) -> bool:
        return self.ever_armed and self.armed is False and self.landed_state == 1

    def wait_until(self, predicate: Callable[["VehicleWatch"], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not predicate(self):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(min(remaining, 0.25))
            return True


# ---------------------------------------------------------------------------- one flight
@dataclass
class Flight:
    """What an ``action`` gets while the companion flies."""

    stub: StubProcess
    proxy: FaultProxy
    companion: CompanionProcess
    watch: VehicleWatch
    log_dir: Path
    notes: dict = field(default_factory=dict)

    def wait_survey_moving(self, timeout_s: float = 60.0, speed_mps: float = 0.4) -> bool:
        """Block until the survey started and the vehicle flies at ``speed_mps`` or more."""
        if self.companion.wait_for_line("[phase] survey for", timeout_s) is None:
            return False
        return self.watch.wait_until(lambda w: w.speed >= speed_mps, timeout_s)


@dataclass
class FaultRun:
    """The outcome of one flight."""

    name: str
    injected: str
    returncode: int | None
    report: dict | None
    stub_counters: dict
    proxy: dict
    truth: dict
    rmse_m: float | None
    wall_time_s: float
    log_dir: Path
    lag_ticks: int | None = None
    stdout: str = ""
    stderr: str = ""
    notes: dict = field(default_factory=dict)

    @property
    def landed(self) -> bool:
        return bool(self.truth.get("landed"))

    @property
    def disarmed(self) -> bool:
        return bool(self.truth.get("disarmed"))

    def companion_drops(self) -> dict[str, int]:
        link = (self.report or {}).get("link") or {}
        d = link.get("dropped") or {}
        return {k: int(v) for k, v in d.items() if k in COMPANION_DROPS and v}

    def stub_drops(self) -> dict[str, int]:
        return {k: int(self.stub_counters.get(k, 0)) for k in STUB_DROPS if self.stub_counters.get(k, 0)}

    def failsafes(self) -> list:
        return list((self.report or {}).get("failsafes") or [])

    def explain(self) -> str:
        return (f"{self.name}: exit {self.returncode}, rmse {self.rmse_m}, lag {self.lag_ticks}, "
                f"truth {self.truth}, notes {self.notes}\n"
                f"--- stdout\n{self.stdout[-2500:]}\n--- stderr\n{self.stderr[-2500:]}")


def survey_rmse(log_dir: str | Path, window_s: float) -> float | None:
    """Tracking RMSE (m) over the first ``window_s`` vehicle seconds of the survey (ticks where
    the virtual target waits at the end of the path left out), from ``ticks.npz``."""
    path = Path(log_dir) / "ticks.npz"
    if not path.is_file():
        return None
    t = np.load(path)
    surveying = t["surveying"] > 0.5
    if not surveying.any():
        return None
    t0 = t["t"][surveying][0]
    waiting = t["gamma"] >= t["gamma_max"] - 1e-9
    mask = surveying & ~waiting & (t["t"] <= t0 + window_s)
    if mask.sum() < 5:
        return None
    e = t["position_error"][mask]
    return float(np.sqrt(np.mean(e**2)))


def lockstep_lag(log_dir: str | Path, max_lag: int = 20) -> int | None:
    """How many control ticks the stub's lockstep ran behind during the survey: the lag ``k`` at
    which the thrust the stub applied just after pose ``i`` equals the companion's thrust of
    tick ``i - k`` (0: each setpoint flown right after the pose it answers). ``None`` if it
    cannot be told."""
    log_dir = Path(log_dir)
    if not (log_dir / "ticks.npz").is_file() or not (log_dir / "ground_truth.npz").is_file():
        return None
    tk, g = np.load(log_dir / "ticks.npz"), np.load(log_dir / "ground_truth.npz")
    sel = np.flatnonzero(tk["surveying"] > 0.5)
    if sel.size < max_lag + 10:
        return None
    idx = np.searchsorted(g["t"], tk["t"][sel] + 0.005)
    ok = idx < g["t"].size
    applied, sent = g["thrust_sp"][idx[ok]], tk["thrust"][sel][ok]
    errs = [float(np.abs(applied[k:] - sent[: sent.size - k]).mean()) for k in range(max_lag + 1)]
    best = int(np.argmin(errs))
    return best if errs[best] < 1e-5 else None


def touchdown(truth_path: str | Path, after_s: float = 0.0) -> dict:
    """From the stub's ground-truth log: did the vehicle end landed and disarmed, and how fast
    was it descending at its last touchdown after vehicle time ``after_s`` (m/s, max of the
    1 s before the landed flag rose: PX4-like land detection lags the contact)."""
    path = Path(truth_path)
    if not path.is_file():
        return {}
    g = np.load(path)
    t, vd, landed, armed = g["t"], g["vd"], g["landed"] > 0.5, g["armed"] > 0.5
    out = {"landed": bool(landed[-1]) if t.size else False,
           "disarmed": bool(not armed[-1]) if t.size else False,
           "touchdown_speed_mps": None, "touchdown_t": None, "disarm_t": None}
    rises = np.flatnonzero(landed[1:] & ~landed[:-1]) + 1
    rises = rises[t[rises] >= after_s]
    if rises.size:
        i = rises[-1]
        sel = (t >= t[i] - 1.0) & (t <= t[i])
        out["touchdown_speed_mps"] = float(np.max(np.abs(vd[sel])))
        out["touchdown_t"] = float(t[i])
        falls = np.flatnonzero(~armed[1:] & armed[:-1]) + 1
        falls = falls[t[falls] >= t[i]]
        if falls.size:
            out["disarm_t"] = float(t[falls[0]])
    out["counters"] = {k[len("counters_"):]: int(g[k]) for k in g.files if k.startswith("counters_")}
    return out


#: the companion on a lossy link: more, shorter command retries (a command and its ack both
#: have to get through; with 4 attempts of 1 s a 20 % loss each way fails ~2 % of commands)
LOSSY_COMPANION = {"link": {"command_timeout_s": 0.25, "command_retries": 10}}
#: the lossy link is flown without lockstep, at 2x real time: in lockstep the stub's wait is
#: released by any setpoint, so every duplicated or reordered setpoint left it one more tick
#: behind the companion (1-3 ticks seen), which tripled the RMSE; the link's own faults do not
LOSSY_SPEED = 2.0
LOSSY_LOCKSTEP = False
LOSSY_STUB: dict | None = None


#: the stub of every other flight: a long lockstep wait (0.5 s of wall time), so a stalled
#: process on a loaded host, a fuzz burst or the companion's 0.3 s watchdog never lets the
#: vehicle fly on without setpoints (at 20x, 0.1 s of wall time is 2 s of vehicle time)
PATIENT_STUB = {"lockstep_timeout_s": 0.5}
HOLD_STUB = PATIENT_STUB
#: the stub of the fuzz flight: a fuzz flood can make the kernel drop a genuine pose or setpoint
#: datagram; the lockstep wait must then give up (0.15 s) before the companion's 0.3 s pose
#: watchdog fires, yet outlast a process stalled by the load
FUZZ_STUB = {"lockstep_timeout_s": 0.15}
#: the fuzz flight at 10x: the stub paces lockstep at --speed too, so the flight (~10 s of wall
#: time) outlasts the fuzz (~5 s at 5000 datagrams/s each way)
FUZZ_SPEED = 10.0


def _yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def fly(name: str, log_dir: str | Path, *, scenario: str = "test1_circle", duration_s: float = 5.0,
        speed: float = 50.0, up: LinkFaults | None = None, down: LinkFaults | None = None,
        seed: int = 0, signing_key: bytes | None = None, stub_config: dict | None = PATIENT_STUB,
        companion_config: dict | None = None, action: Callable[[Flight], None] | None = None,
        tap: Callable[[str, bytes], None] | None = None, window_s: float | None = None,
        injected: str = "", timeout_s: float = 150.0, after_exit: Callable[[Flight], None] | None = None,
        lockstep: bool = True) -> FaultRun:
    """Fly ``scenario`` through a ``FaultProxy`` with the given faults; ``action(flight)`` runs
    in this thread while the companion flies (start a spoofer, kill it, send a signal, ...)."""
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    stub_args: list[str] = []
    comp_args = ["--scenario", str(builtin_path("scenarios", f"{scenario}.yaml")), "--log-dir", str(log_dir),
                 "--duration", f"{duration_s:g}", "--backend", "pymavlink"]
    if signing_key is not None:
        key_file = log_dir / "signing.key"
        key_file.write_text(signing_key.hex() + "\n")
        os.chmod(key_file, 0o600)
        stub_args += ["--signing-key", str(key_file)]
        comp_args += ["--signing-key", str(key_file)]
    if stub_config:
        stub_args += ["--config", str(_yaml(log_dir / "stub.yaml", stub_config))]
    if companion_config:
        comp_args += ["--config", str(_yaml(log_dir / "companion.yaml", companion_config))]
    truth_path = log_dir / "ground_truth.npz"
    watch = VehicleWatch()

    def taps(direction: str, data: bytes) -> None:
        watch.tap(direction, data)
        if tap is not None:
            tap(direction, data)

    t0 = time.monotonic()
    notes: dict = {}
    with StubProcess(speed, lockstep, stub_args, log_file=truth_path, output=log_dir / "stub.out") as stub:
        with FaultProxy(("127.0.0.1", stub.port), up, down, seed=seed, tap=taps,
                        lifetime_s=timeout_s + 60) as proxy:
            with CompanionProcess(["--url", proxy.url] + comp_args) as comp:
                flight = Flight(stub, proxy, comp, watch, log_dir, notes)
                try:
                    if action is not None:
                        action(flight)
                finally:
                    code = comp.wait(timeout_s)
                if after_exit is not None:
                    after_exit(flight)
                stdout, stderr = comp.stdout, comp.stderr
            proxy_counts = proxy.snapshot()
    wall = time.monotonic() - t0
    report_path = log_dir / "report.json"
    report = json.loads(report_path.read_text()) if report_path.is_file() else None
    truth = touchdown(truth_path, notes.get("touchdown_after_s", 0.0))
    counters = truth.pop("counters", {})
    rmse = survey_rmse(log_dir, window_s if window_s is not None else duration_s)
    return FaultRun(name, injected, code, report, counters, proxy_counts, truth, rmse, wall, log_dir,
                    lockstep_lag(log_dir), stdout, stderr, notes)


def lossy_link(speed: float) -> LinkFaults:
    """20 % loss, 30 ms jitter, 5 % duplicates, 5 % reordering (vehicle time, scaled)."""
    return LinkFaults(loss=0.2, jitter_s=0.030, duplicate=0.05, reorder=0.05,
                      reorder_hold_s=0.05).scaled(speed)
