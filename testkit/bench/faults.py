"""`companion bench faults`: link faults, spoofing, fuzz, kill -9 and signals, one flight each.

Every flight runs ``sitl-stub`` (lockstep) and ``companion run`` as processes with a
``FaultProxy`` between them on the loopback (a clean proxy for the reference flight), so the
same harness injects the faults, watches the vehicle's own telemetry (``VehicleWatch``) and
counts what went over the link. For each fault the table shows what was injected, how many
frames were dropped or refused (companion side from ``report.json``'s link statistics, stub
side from the counters in its ``--log`` file), the tracking RMSE of the survey
(``survey_rmse``; test1_circle is flown to its end, whose RMSE repeats from flight to flight)
and its ratio to the matching clean flight, and whether the vehicle ended landed and disarmed
(the stub's ground truth); the figures behind it follow (blackout detection delay, touchdown
speed after kill -9, spoofed and fuzz frame counts, the stub's lockstep lag).

Link delays are given in vehicle time and scaled to wall time by the simulation speed (30 ms of
jitter at 2x is 15 ms of wall time); the companion's link watchdog works in wall time, as
designed, so the blackout is 2 s of wall time. The default speed is 20x, not 50x: at 50x the
stub's lockstep can lock several ticks behind the companion (see ``lockstep_lag``), which
spoils RMSE comparisons. ``fly(...)`` is also what ``tests/faults`` use.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import yaml

from companion.errors import InputError
from testkit.faultproxy import FaultProxy, LinkFaults
from testkit.launch import CompanionProcess, StubProcess
from companion.mavlink_io.codec import MavlinkCodec
from companion.scenario import builtin_path

__all__ = ["add_arguments", "main", "fly", "Flight", "FaultRun", "VehicleWatch", "survey_rmse",
           "lockstep_lag", "detection_delay", "HOLD_STUB", "PATIENT_STUB", "LOSSY_STUB", "LOSSY_COMPANION",
           "LOSSY_SPEED", "LOSSY_LOCKSTEP", "FUZZ_STUB", "FUZZ_SPEED",
           "touchdown", "STUB_DROPS", "COMPANION_DROPS", "lossy_link", "run_all"]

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


# ---------------------------------------------------------------------------- the faults
def lossy_link(speed: float) -> LinkFaults:
    """20 % loss, 30 ms jitter, 5 % duplicates, 5 % reordering (vehicle time, scaled)."""
    return LinkFaults(loss=0.2, jitter_s=0.030, duplicate=0.05, reorder=0.05,
                      reorder_hold_s=0.05).scaled(speed)


def run_all(out_dir: Path, speed: float = 20.0, duration_s: float = 40.0, duration3_s: float = 15.0,
            fuzz_count: int = 100_000, say=print) -> list[FaultRun]:
    """Every fault of the table, one flight each (test1_circle unless said); returns the runs."""
    from testkit.spoofer import Fuzzer, SpoofThread, Spoofer

    runs: list[FaultRun] = []
    key = os.urandom(32)

    def done(run: FaultRun) -> FaultRun:
        runs.append(run)
        say(f"  {run.name}: exit {run.returncode}, {run.wall_time_s:.1f} s wall")
        return run

    done(fly("clean", out_dir / "clean", speed=speed, duration_s=duration_s, injected="nothing (a clean proxy)"))

    lossy = lossy_link(LOSSY_SPEED)
    common3 = dict(scenario="test3_six_near_a", speed=LOSSY_SPEED, duration_s=duration3_s, stub_config=LOSSY_STUB,
                   companion_config=LOSSY_COMPANION, lockstep=LOSSY_LOCKSTEP)
    done(fly("clean, scenario 3", out_dir / "clean3", injected=f"nothing (test3_six_near_a at {LOSSY_SPEED:g}x, no lockstep)", **common3))
    done(fly("loss+jitter+dup+reorder", out_dir / "lossy", up=lossy, down=lossy, seed=7,
             injected=f"test3 at {LOSSY_SPEED:g}x, no lockstep; both ways 20% loss, 30 ms jitter, 5% dup, 5% reorder", **common3))

    def blackout(f: Flight) -> None:
        if f.wait_survey_moving():
            f.notes["blackout"] = f.proxy.blackout("down", 2.0)
    run = done(fly("pose blackout 2 s", out_dir / "blackout", speed=speed, duration_s=duration_s,
                   action=blackout, injected="stub->companion dropped for 2 s (wall)"))
    run.notes.update(detection_delay(run))
    run.notes.pop("blackout", None)

    def up_blackout(f: Flight) -> None:
        if f.wait_survey_moving():
            f.proxy.blackout("up", 2.0)
    run = done(fly("setpoint blackout 2 s", out_dir / "up_blackout", speed=speed, duration_s=duration_s,
                   action=up_blackout, stub_config={"lockstep_timeout_s": 0.05}, injected="companion->stub dropped for 2 s (wall)"))
    run.notes["failsafe"] = (run.failsafes() or [{}])[0].get("message")

    box: dict = {}

    def spoof(f: Flight) -> None:
        spoofer = box["spoofer"] = Spoofer(("127.0.0.1", f.stub.port), lambda: f.proxy.client)
        f.companion.wait_for_line("[phase] OFFBOARD", 60.0)
        thread = SpoofThread(spoofer, period_s=0.005, max_rounds=5000).start()
        f.companion.wait_for_line("[phase] landing", 60.0)
        spoofer.companion_enabled.clear()
        f.companion.wait_for_line("[phase] landed and disarmed", 60.0)
        thread.stop()

    def record(direction: str, data: bytes) -> None:
        if "spoofer" in box:
            box["spoofer"].record(direction, data)
    done(fly("clean, signed", out_dir / "signed", speed=speed, duration_s=duration_s, signing_key=key,
             injected="nothing (signed link)"))
    run = done(fly("spoofing, signed", out_dir / "spoof", speed=speed, duration_s=duration_s, signing_key=key,
                   action=spoof, tap=record, injected="unsigned, wrong-key, replayed setpoints+commands"))
    sp = box.pop("spoofer")
    run.notes.update(spoofed_to_vehicle=sp.to_vehicle_total(), spoofed_by_form=sp.by_form(),
                     spoofed_to_companion=sp.sent["unsigned_to_companion"])
    sp.close()

    fuzzer = Fuzzer(None, count=fuzz_count, rate_hz=5_000.0, seed=11, max_frames=10)

    def fuzz(f: Flight) -> None:
        fuzzer.inject = f.proxy.inject
        fuzzer.can_send = lambda d: d == "up" or f.proxy.client is not None
        fuzzer.start()
        fuzzer.done.wait(120.0)
        f.notes["companion_alive_when_fuzz_done"] = f.companion.proc.poll() is None
        fuzzer.stop()
    run = done(fly("fuzz", out_dir / "fuzz", speed=FUZZ_SPEED, duration_s=duration_s, action=fuzz, stub_config=FUZZ_STUB,
                   companion_config={"link": {"target_system": 1}},
                   injected=f"{fuzz_count} hostile frames each way"))
    run.notes.update(fuzz_frames=dict(fuzzer.sent), fuzz_datagrams=dict(fuzzer.datagrams),
                     fuzz_seconds=round((fuzzer.finished_at or 0) - (fuzzer.started_at or 0), 2))

    def kill(f: Flight) -> None:
        if f.wait_survey_moving():
            f.notes["touchdown_after_s"] = f.watch.time_s
            f.companion.kill()
            f.companion.proc.wait()
            f.notes["stub_landed_disarmed"] = f.watch.wait_until(lambda w: w.on_ground_disarmed, 60.0)
    done(fly("kill -9", out_dir / "kill9", speed=speed, duration_s=duration_s, action=kill, injected="SIGKILL to the companion mid-survey"))

    for signame in ("SIGINT", "SIGTERM"):
        def interrupt(f: Flight, sig=getattr(signal, signame)) -> None:
            if f.wait_survey_moving():
                f.companion.send_signal(sig)
        done(fly(signame, out_dir / signame.lower(), speed=speed, duration_s=duration_s, action=interrupt,
                 injected=f"{signame} to the companion mid-survey"))
    return runs


def detection_delay(run: FaultRun) -> dict:
    """Wall seconds from the blackout start to the companion's failsafe record."""
    b = run.notes.get("blackout")
    fs = run.failsafes()
    if not b or not fs:
        return {"detection_delay_s": None}
    first = min(fs, key=lambda e: e.get("wall_time", math.inf))
    return {"detection_delay_s": float(first["wall_time"]) - b["start"],
            "failsafe": first.get("message")}


def _fmt(x, spec=".4f") -> str:
    return "-" if x is None else format(x, spec)


def table(runs: list[FaultRun]) -> list[str]:
    """One line per flight: exit, ground truth, RMSE (and its ratio to the matching clean
    flight), frames refused by each side, what was injected."""
    ref = {r.name: r.rmse_m for r in runs}
    lines = [f"{'fault':<24} {'exit':>4} {'landed':>6} {'disarmed':>8} {'RMSE m':>7} {'x clean':>7}  "
             f"{'companion refused':<36} {'stub refused':<40} injected"]
    for r in runs:
        if "scenario 3" in r.name or r.name.startswith("loss"):
            base = ref.get("clean, scenario 3")
        elif "signed" in r.name:
            base = ref.get("clean, signed")
        else:
            base = ref.get("clean")
        full = r.report is not None and str(r.report.get("end_reason")) in ("duration reached", "waypoints done")
        rmse = r.rmse_m if full else None
        ratio = (rmse / base) if (rmse and base) else None
        cd, sd = r.companion_drops(), r.stub_drops()
        cs = "-" if r.report is None else f"{sum(cd.values())} " + ",".join(
            f"{k}:{v}" for k, v in sorted(cd.items(), key=lambda kv: -kv[1])[:3])
        ss = f"{sum(sd.values())} " + ",".join(f"{k}:{v}" for k, v in sorted(sd.items(), key=lambda kv: -kv[1])[:3])
        lines.append(f"{r.name:<24} {str(r.returncode):>4} {str(r.landed):>6} {str(r.disarmed):>8} "
                     f"{_fmt(rmse):>7} {_fmt(ratio, '.2f'):>7}  {cs:<36.36} {ss:<40.40} {r.injected}")
    return lines


def details(runs: list[FaultRun]) -> list[str]:
    """Per flight: the figures behind the table (detection delay, touchdown speed, counts)."""
    out = []
    for r in runs:
        extra = {k: v for k, v in r.notes.items() if k not in ("blackout",)}
        extra["lockstep_lag_ticks"] = r.lag_ticks
        if r.truth.get("touchdown_speed_mps") is not None:
            extra["touchdown_speed_mps"] = round(r.truth["touchdown_speed_mps"], 3)
        px = {d: {k: v for k, v in c.items() if k != "forwarded" and v} for d, c in r.proxy.items()}
        out.append(f"{r.name}: {json.dumps(extra, default=str)}; proxy {json.dumps(px)}")
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speed", type=float, default=20.0, help="simulation speed (lockstep), default 20")
    parser.add_argument("--duration", type=float, default=40.0,
                        help="survey seconds of test1_circle (default 40: to its end, ~35 s)")
    parser.add_argument("--duration3", type=float, default=15.0,
                        help="survey seconds of test3_six_near_a for the lossy link (default 15)")
    parser.add_argument("--fuzz-count", type=int, default=100_000, help="fuzz datagrams each way (default 100000)")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")


def main(args: argparse.Namespace) -> int:
    if not (args.speed > 0 and math.isfinite(args.speed)):
        raise InputError(f"--speed: expected a positive number, got {args.speed}")
    if not (args.duration > 0 and math.isfinite(args.duration)):
        raise InputError(f"--duration: expected a positive number of seconds, got {args.duration}")
    if not (args.duration3 > 0 and math.isfinite(args.duration3)):
        raise InputError(f"--duration3: expected a positive number of seconds, got {args.duration3}")
    if not 1 <= args.fuzz_count <= 10_000_000:
        raise InputError(f"--fuzz-count: expected 1..10000000, got {args.fuzz_count}")
    with tempfile.TemporaryDirectory(prefix="bench-faults-") as tmp:
        out = Path(args.out) if args.out else Path(tmp)
        print(f"companion bench faults: test1_circle ({args.duration:g} s survey) at {args.speed:g}x lockstep; "
              f"test3_six_near_a ({args.duration3:g} s) at {LOSSY_SPEED:g}x, no lockstep, for the lossy link",
              flush=True)
        runs = run_all(out, args.speed, args.duration, args.duration3, args.fuzz_count)
        print()
        for line in table(runs) + [""] + details(runs):
            print(line)
    return 0
