"""`companion bench latency`: never late, measured (issue 13).

Flies ``companion run`` against ``sitl-stub`` (``testkit.launch.StubProcess``, loopback UDP) per
case and backend, and prints side by side:

- the setpoint gap p50 / p99 / p99.9 / max in pose periods (``report.json`` ``setpoint_gap``,
  vehicle time) and the wall-time gap p99.9 in ms;
- companion CPU per survey tick in µs: ``utime + stime`` of ``/proc/<pid>/stat`` (whole process,
  planner worker included) and of ``/proc/<pid>/task/<pid>/stat`` (the event-loop thread that
  runs the tick), sampled every 10 ms and interpolated at the first and last survey setpoint
  (``sent_wall_s``, the same monotonic clock), divided by the survey ticks;
- each thread's CPU per survey tick (``testkit.bench.profiled`` names them); with ``--profile``
  the event loop's top functions over the survey (cProfile, timed by thread CPU);
- the stub's CPU per tick (whole process, the same way); the real-time factor
  (``report.json``) and the peak ``VmRSS`` over 5-15 % and 85-95 % of the survey (the
  planner's mixture evaluations allocate and free tens of MB: one sample lands anywhere on
  that sawtooth).

Cases: ``thesis`` (the default scenario, lockstep, a long survey), ``mixture1000`` (a seeded
1000-component random map) and ``grid5000`` (a 5000 x 5000 grid): maps the planner is genuinely
slow on; ``cpu`` (the default scenario at real time, no lockstep, with the companion limited to
``--cpu-fraction`` of a core, once per ``--cpu-model``: ``duty``, cgroup v2 ``cpu.max`` when
writable, else a SIGSTOP/SIGCONT duty cycle on its pid; ``slow``, each burst of its CPU
stretched to ``1 / fraction`` (``testkit.bench.cpu_limit``; the table says which ran). After the first flight, the decode + pose assembly CPU
per pose with every frame decoded and with the vehicle's fast path is measured on the autopilot
frames of its ``flight.tlog``. ``live``: the thesis case with ``--live`` and a viewer (``live_view``).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.mavlink_io.pose import PoseAssembler, frame_source
from companion.mavlink_io.vehicle import READ_IDS
from companion.scenario import builtin_path
from mavwire.codec import MavlinkCodec
from testkit.bench.late import gc_summary, late_causes, read_gclog
from testkit.bench.live_view import live_case, live_goal_lines
from testkit.bench.cpu_limit import MODELS as CPU_MODELS, CpuLimit
from testkit.bench.proc_sampler import ProcSampler, interp as _interp, rss_peak as _rss_peak
from testkit.launch import StubProcess
from companion.live.progress import track

CASES = ("thesis", "mixture1000", "grid5000", "cpu", "live")
GOALS = {"gap_p99_9": 1.5, "gap_max": 3.0, "cpu_tick_us": 100.0, "mavsdk_ratio": 2.0, "rtf": 100.0,
         "rss_drift": 0.10}
_LPN, _ATT_Q = 32, 31
_POSE_IDS = frozenset({_LPN, _ATT_Q})


# ---------------------------------------------------------------------------------- measuring
def tlog_frames(path: Path, skip_component: int = 191) -> list[bytes]:
    """Frames of a ``.tlog`` not sent by ``skip_component`` (the companion's own)."""
    data, out, pos = path.read_bytes(), [], 0
    while pos + 9 < len(data):
        start = pos + 8
        b = data[start]
        if b == 0xFD:
            n = 12 + data[start + 1] + (13 if data[start + 2] & 1 else 0)
            comp = data[start + 6]
        elif b == 0xFE:
            n, comp = 8 + data[start + 1], data[start + 4]
        else:
            break
        if comp != skip_component:
            out.append(data[start:start + n])
        pos = start + n
    return out


def receive_us_per_pose(frames: list[bytes], fast: bool, repeat: int = 3) -> float:
    """CPU µs per pose of the receive path over ``frames`` (best of ``repeat``): the codec and
    the pose assembly. ``fast=False``: every frame decoded by pymavlink, the pose assembled from
    the message objects (before issue 13); ``True``: the vehicle's path (``READ_IDS`` minus the
    pose ids decoded, the pose ids read from their checked frames)."""
    poses = sum(1 for f in frames if frame_source(f)[0] == _LPN)
    if not poses:
        return math.nan
    best = math.inf
    for _ in range(repeat):
        codec = MavlinkCodec(200, 191, wanted=READ_IDS - _POSE_IDS if fast else None)
        asm = PoseAssembler()
        t0 = time.process_time_ns()
        for f in frames:
            items = codec.feed(f)
            if fast:
                for raw in codec.unread:
                    mid = frame_source(raw)[0]
                    if mid == _ATT_Q:
                        asm.attitude_frame(raw)
                    elif mid == _LPN:
                        asm.local_position_frame(raw, 0.0)
            else:
                for msg, _ in items:
                    mid = msg.get_msgId()
                    if mid == _ATT_Q:
                        asm.attitude(msg)
                    elif mid == _LPN:
                        asm.local_position(msg, 0.0)
        best = min(best, time.process_time_ns() - t0)
    return best / 1000.0 / poses


# ---------------------------------------------------------------------------------- flying
@dataclass
class Case:
    name: str
    scenario: dict
    lockstep: bool = True
    cpu_fraction: float | None = None
    cpu_model: str = "duty"
    extra: dict = field(default_factory=dict)


def _grid_map(path: Path, n: int = 5000) -> Path:
    """A smooth 5000 x 5000 grid (four Gaussian bumps) over [-15, 15]^2, as ``.npz``."""
    if not path.is_file():
        x = np.linspace(-15.0, 15.0, n)
        values = np.zeros((n, n))
        for (mn, me, s, w) in ((-5, 4, 3.0, 1.0), (6, -3, 2.0, 0.8), (2, 8, 4.0, 0.6), (-8, -8, 2.5, 0.7)):
            values += w * np.exp(-0.5 * ((x[:, None] - mn) ** 2 + (x[None, :] - me) ** 2) / s ** 2)
        np.savez(path, values=values, bounds=np.array([-15.0, 15.0, -15.0, 15.0]))
    return path


def build_cases(names: list[str], out: Path, survey_s: float, short_s: float, fraction: float,
                cpu_models: tuple[str, ...] = ("duty",)) -> list[Case]:
    def scen(name: str, duration: float, **src) -> dict:
        return {"name": name, "start": [-9.0, 9.0], **src, "companion": {
            "mission": {"altitude_m": 1.0, "duration_s": duration}, "planner": {"mode": "coverage"},
            "follower": {"v_des": 0.7}}}
    default_map = str(builtin_path("maps", "default.yaml"))
    made = {
        "thesis": lambda: Case("thesis", scen("thesis", survey_s, map=default_map)),
        "mixture1000": lambda: Case("mixture1000", scen("mixture1000", short_s, random_map={
            "seed": 13, "components": 1000, "bounds": [-15, 15, -15, 15]})),
        "grid5000": lambda: Case("grid5000", scen("grid5000", short_s, map=str(_grid_map(out / "grid5000.npz")))),
        "live": lambda: live_case(Case, scen("live", survey_s, map=default_map)),
    }
    cases = []
    for n in names:
        if n == "cpu":    # one case per model: "cpu0.1" (duty, the name it always had), "cpu0.1slow"
            cases += [Case(f"cpu{fraction:g}{'' if m == 'duty' else m}", scen("cpu", short_s, map=default_map),
                           lockstep=False, cpu_fraction=fraction, cpu_model=m) for m in cpu_models]
        else:
            cases.append(made[n]())
    return cases


def fly(case: Case, backend: str, out: Path, speed: float, timeout_s: float, profile: bool = False,
        gc_freeze: bool = True) -> dict:
    """One flight of ``case``; the figures of one table row. The companion runs through
    ``testkit.bench.profiled`` (threads named for the per-thread CPU; ``profile``: the event
    loop under cProfile, ``event-loop.pstats`` in the flight's folder)."""
    log_dir = out / f"{case.name}-{backend}"
    log_dir.mkdir(parents=True, exist_ok=True)
    scen_path = log_dir / "scenario.json"     # JSON is YAML: the scenario reader takes it
    scen_path.write_text(json.dumps(case.scenario))
    stub_speed = speed if case.lockstep else 1.0
    row: dict = {"case": case.name, "backend": backend, "limit": "-"}
    with StubProcess(stub_speed, case.lockstep, log_file=log_dir / "ground_truth.npz",
                     output=log_dir / "stub.out") as stub:
        prof = ([] if gc_freeze else ["--no-gc-freeze"]) + ["--gclog", str(log_dir / "gc.jsonl")]
        prof += ["--pstats", str(log_dir / "event-loop.pstats")] if profile else []
        cmd = [sys.executable, "-m", "testkit.bench.profiled", *prof, "run", "--url", stub.companion_url, "--scenario", str(scen_path),
                                     "--log-dir", str(log_dir), "--backend", backend] + case.extra.get("args", [])
        with open(log_dir / "companion.out", "w") as sink:
            proc = subprocess.Popen(cmd, stdout=sink, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
            sampler, stub_sampler = ProcSampler(proc.pid, threads=True), ProcSampler(stub.proc.pid)
            viewer = case.extra["viewer"]() if "viewer" in case.extra else None
            limit = CpuLimit(proc.pid, case.cpu_fraction, model=case.cpu_model) if case.cpu_fraction else None
            try:
                row["exit"] = proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                proc.send_signal(signal.SIGINT)
                row["exit"] = proc.wait(timeout=30.0)
            finally:
                if limit is not None:
                    limit.stop()
                    row["limit"] = (f"{limit.method}; {limit.stops} stops, checks late by up to "
                                    f"{limit.late_s * 1e3:.1f} ms{'' if limit.realtime else ' (no SCHED_FIFO)'}")
                rows, stub_rows = sampler.stop(), stub_sampler.stop()
                if viewer is not None:
                    row["viewer_msgs"] = viewer.close()
    report_path = log_dir / "report.json"
    report = json.loads(report_path.read_text()) if report_path.is_file() else {}
    row.update(log_dir=str(log_dir), rtf=report.get("real_time_factor"),
               failsafes=len(report.get("failsafes") or []))
    gap = report.get("setpoint_gap") or {}
    period, veh = gap.get("pose_period_s"), gap.get("vehicle_s") or {}
    for k in ("p50", "p99", "p99_9", "max"):
        row[f"gap_{k}"] = veh[k] / period if period and veh.get(k) is not None else None
    row["wall_gap_p99_9_ms"] = ((gap.get("wall_s") or {}).get("p99_9") or math.nan) * 1e3
    ticks_path = log_dir / "ticks.npz"
    if ticks_path.is_file():
        with np.load(ticks_path) as z:
            surv = (z["surveying"] > 0.5) & (z["streaming"] > 0.5) & (z["sent_wall_s"] > 0)
            sent, t_surv = z["sent_wall_s"][surv], z["t"][surv]
            gmax, tick_us = z["gamma_max"][surv], z["tick_us"][surv]
        if t_surv.size > 1 and period:   # the survey alone (the stream's start excluded)
            row["survey_gap_max"] = float(np.diff(t_surv).max() / period)
            gcs = read_gclog(log_dir / "gc.jsonl")
            row["late"] = late_causes(t_surv, sent, gmax, tick_us, period, gcs)
            row["gc"] = gc_summary(gcs, float(sent[0]), float(sent[-1]))
        if sent.size > 1 and len(rows) > 1:
            a, b, n = float(sent[0]), float(sent[-1]), sent.size - 1
            row["cpu_tick_us"] = (_interp(rows, 1, b) - _interp(rows, 1, a)) / n * 1e6
            row["cpu_main_us"] = (_interp(rows, 2, b) - _interp(rows, 2, a)) / n * 1e6
            row["stub_us"] = (_interp(stub_rows, 1, b) - _interp(stub_rows, 1, a)) / n * 1e6
            row["rss10"], row["rss90"] = (_rss_peak(rows, a + (f - 0.05) * (b - a), a + (f + 0.05) * (b - a))
                                          for f in (0.1, 0.9))
            row["survey_ticks"] = int(sent.size)
            row["threads_us"] = sampler.threads_at(a, b, n)
    return row


# ---------------------------------------------------------------------------------- printing
def _f(v, spec: str, unit: str = "") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec) + unit


def print_table(rows: list[dict]) -> None:
    head = (f"{'case':<12}{'backend':<10}{'exit':>5}{'gap p50':>8}{'p99':>6}{'p99.9':>7}{'max':>6}{'srv max':>8}"
            f"{'wall p99.9':>11}{'CPU/tick':>10}{'loop/tick':>10}{'stub/tick':>10}{'RTF':>7}{'RSS10%':>8}{'RSS90%':>8}"
            f"{'drift':>7}  limit")
    print(head)
    print("-" * len(head))
    for r in rows:
        rss10, rss90 = r.get("rss10"), r.get("rss90")
        drift = (rss90 / rss10 - 1.0) if rss10 and rss90 else None
        r["rss_drift"] = drift
        print(f"{r['case']:<12}{r['backend']:<10}{r.get('exit', 'n/a'):>5}{_f(r.get('gap_p50'), '.2f'):>8}"
              f"{_f(r.get('gap_p99'), '.2f'):>6}{_f(r.get('gap_p99_9'), '.2f'):>7}{_f(r.get('gap_max'), '.1f'):>6}"
              f"{_f(r.get('survey_gap_max'), '.1f'):>8}"
              f"{_f(r.get('wall_gap_p99_9_ms'), '.1f', ' ms'):>11}{_f(r.get('cpu_tick_us'), '.0f', ' us'):>10}"
              f"{_f(r.get('cpu_main_us'), '.0f', ' us'):>10}{_f(r.get('stub_us'), '.0f', ' us'):>10}"
              f"{_f(r.get('rtf'), '.0f', 'x'):>7}"
              f"{_f(rss10 and rss10 / 2**20, '.0f', 'M'):>8}{_f(rss90 and rss90 / 2**20, '.0f', 'M'):>8}"
              f"{_f(drift and drift * 100, '+.1f', '%'):>7}  {r['limit']}", flush=True)


def print_threads(row: dict, profile: bool, top: int = 25) -> None:
    """The per-thread CPU per survey tick of one flight; with ``profile`` the event loop's top
    functions (own and cumulative CPU, µs per survey tick; cProfile's overhead included)."""
    threads = row.get("threads_us") or {}
    print(f"  {row['case']}/{row['backend']} CPU per survey tick by thread: " + ", ".join(
        f"{k} {v:.0f} us" for k, v in sorted(threads.items(), key=lambda kv: -kv[1]) if v >= 0.5), flush=True)
    if row.get("late") is not None:
        print("    survey setpoints >= 2 pose periods late, by cause: " + ", ".join(
            f"{k} {v}" for k, v in row["late"].items()) + "; collections in the survey: " + ", ".join(
            f"gen{g} {d['n']} (max {d['max_cpu_ms']:.1f} ms CPU, {d['max_wall_ms']:.1f} wall)"
            for g, d in row["gc"].items()), flush=True)
    path = Path(row["log_dir"]) / "event-loop.pstats"
    if profile and path.is_file():
        import pstats
        st = pstats.Stats(str(path))
        ticks = max(row.get("survey_ticks") or 1, 1)
        items = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:top]   # (cc, nc, tt, ct, callers)
        for (file, line, fn), (_cc, nc, tt, ct, _callers) in items:
            print(f"    {tt / ticks * 1e6:7.1f} us own {ct / ticks * 1e6:7.1f} us cum {nc / ticks:6.2f} calls"
                  f"  {Path(file).name}:{line} {fn}")


def goal_lines(rows: list[dict]) -> list[str]:
    """One line per goal: the worst figure over the rows, its ratio to the goal, met or missed."""
    def worst(key, pick=max, only=lambda r: True):
        vals = [(r[key], r) for r in rows if only(r) and r.get(key) is not None and math.isfinite(r[key])]
        return pick(vals, key=lambda x: x[0]) if vals else (None, None)

    def line(label, value, goal, at, better_low=True):
        if value is None:
            return f"{label}: n/a (goal {goal:g})"
        ok = value <= goal if better_low else value >= goal
        return (f"{label}: {value:.3g} (goal {'<=' if better_low else '>='} {goal:g}, ratio "
                f"{value / goal:.2f}) {'met' if ok else 'MISSED'}  [{at['case']}/{at['backend']}]")
    out = []
    v, r = worst("gap_p99_9")
    out.append(line("setpoint gap p99.9, pose periods", v, GOALS["gap_p99_9"], r))
    v, r = worst("gap_max")
    out.append(line("setpoint gap max, pose periods", v, GOALS["gap_max"], r))
    v, r = worst("survey_gap_max")
    out.append(line("setpoint gap max over the survey, pose periods", v, GOALS["gap_max"], r))
    pym = lambda r: r["backend"] == "pymavlink" and r["case"] == "thesis"
    v, r = worst("cpu_tick_us", only=pym)
    out.append(line("CPU per survey tick, pymavlink, us", v, GOALS["cpu_tick_us"], r))
    m, rm = worst("cpu_tick_us", only=lambda r: r["backend"] == "mavsdk" and r["case"] == "thesis")
    if v and m:
        out.append(line("CPU per tick, MAVSDK / pymavlink", m / v, GOALS["mavsdk_ratio"], rm))
    v, r = worst("rtf", pick=min, only=lambda r: r["case"] == "thesis")
    out.append(line("lockstep real-time factor, thesis scenario", v, GOALS["rtf"], r, better_low=False))
    v, r = worst("rss_drift", pick=lambda vals, key: max(vals, key=lambda x: abs(x[0])))
    out.append(line("RSS drift 10 % -> 90 % of the survey", v and abs(v), GOALS["rss_drift"], r))
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--backend", action="append", choices=("pymavlink", "mavsdk"),
                        help="repeatable (default: both)")
    parser.add_argument("--case", action="append", choices=CASES, help="repeatable (default: all)")
    parser.add_argument("--cpu-fraction", type=float, default=0.1, help="core share of the 'cpu' case (default 0.1)")
    parser.add_argument("--cpu-model", action="append", choices=CPU_MODELS,
                        help="repeatable; the 'cpu' case once per model (default: both): duty = the share of "
                             "every 20 ms (cgroup v2 or SIGSTOP), slow = CPU bursts stretched by 1/fraction")
    parser.add_argument("--survey-s", type=float, default=600.0, help="survey of the thesis case, vehicle s (default 600)")
    parser.add_argument("--short-survey-s", type=float, default=40.0, help="survey of the other cases (default 40)")
    parser.add_argument("--speed", type=float, default=math.inf, help="stub speed cap in lockstep (default inf)")
    parser.add_argument("--timeout-s", type=float, default=900.0, help="wall limit per flight (default 900)")
    parser.add_argument("--profile", action="store_true",
                        help="the event loop under cProfile: its top functions printed (slows the loop)")
    parser.add_argument("--no-gc-freeze", action="store_true",
                        help="the control tick leaves the heap to the collector (to measure the freeze)")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")


def main(args: argparse.Namespace) -> int:
    for name in ("survey_s", "short_survey_s", "speed", "timeout_s"):
        if not getattr(args, name) > 0:
            raise InputError(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
    if not 0.0 < args.cpu_fraction <= 1.0:
        raise InputError(f"--cpu-fraction must be in (0, 1], got {args.cpu_fraction}")
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-latency-"))
    out.mkdir(parents=True, exist_ok=True)
    backends = args.backend or ["pymavlink", "mavsdk"]
    cases = build_cases(args.case or list(CASES), out, args.survey_s, args.short_survey_s, args.cpu_fraction,
                        tuple(args.cpu_model or CPU_MODELS))
    print(f"latency: {len(cases)} case(s) x {len(backends)} backend(s), logs in {out}", file=sys.stderr)
    rows = []
    for case in track(cases, "latency cases"):
        for backend in backends:
            print(f"  flying {case.name} with {backend} ...", file=sys.stderr, flush=True)
            rows.append(fly(case, backend, out, args.speed, args.timeout_s, args.profile, not args.no_gc_freeze))
            print_threads(rows[-1], args.profile)
            tlog = Path(rows[-1]["log_dir"]) / "flight.tlog"
            if len(rows) == 1 and tlog.is_file():
                frames = tlog_frames(tlog)
                full, fast = receive_us_per_pose(frames, False), receive_us_per_pose(frames, True)
                print(f"decode + pose assembly CPU per pose ({len(frames)} autopilot frames of "
                      f"{rows[0]['case']}): all decoded {full:.1f} us, vehicle's fast path {fast:.1f} us "
                      f"({full / fast:.1f}x less)", flush=True)
    print_table(rows)
    (out / "latency.json").write_text(json.dumps(rows, indent=1))
    lines = goal_lines(rows) + live_goal_lines(rows)
    for line in lines:
        print(line)
    print("failsafes / non-zero exits: " + (", ".join(f"{r['case']}/{r['backend']}: exit {r.get('exit')}, "
          f"{r['failsafes']} failsafe(s)" for r in rows if r.get("exit") != 0 or r["failsafes"]) or "none"))
    return 0 if all("MISSED" not in line and "n/a" not in line for line in lines) else 1
