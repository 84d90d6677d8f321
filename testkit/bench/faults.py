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
spoils RMSE comparisons. ``fly(...)`` (``testkit.bench.fault_flights``, importable from here too)
is also what ``tests/faults`` use.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import tempfile
from pathlib import Path

from companion.errors import InputError
from companion.live.progress import bar
from testkit.bench.fault_flights import (COMPANION_DROPS, FUZZ_SPEED, FUZZ_STUB, HOLD_STUB, LOSSY_COMPANION,
                                         LOSSY_LOCKSTEP, LOSSY_SPEED, LOSSY_STUB, PATIENT_STUB, STUB_DROPS,
                                         FaultRun, Flight, VehicleWatch, fly, lockstep_lag, lossy_link,
                                         survey_rmse, touchdown)

__all__ = ["add_arguments", "main", "fly", "Flight", "FaultRun", "VehicleWatch", "survey_rmse",
           "lockstep_lag", "detection_delay", "HOLD_STUB", "PATIENT_STUB", "LOSSY_STUB", "LOSSY_COMPANION",
           "LOSSY_SPEED", "LOSSY_LOCKSTEP", "FUZZ_STUB", "FUZZ_SPEED",
           "touchdown", "STUB_DROPS", "COMPANION_DROPS", "lossy_link", "run_all"]


# ---------------------------------------------------------------------------- the faults
FAULT_FLIGHTS = 11  # the flights run_all makes (its progress bar's total)


def run_all(out_dir: Path, speed: float = 20.0, duration_s: float = 40.0, duration3_s: float = 15.0,
            fuzz_count: int = 100_000, say=print) -> list[FaultRun]:
    """Every fault of the table, one flight each (test1_circle unless said); returns the runs."""
    from testkit.fuzz import Fuzzer
    from testkit.spoofer import SpoofThread, Spoofer

    runs: list[FaultRun] = []
    key = os.urandom(32)

    flights = bar("fault flights", FAULT_FLIGHTS)

    def done(run: FaultRun) -> FaultRun:
        runs.append(run)
        flights.advance()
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
