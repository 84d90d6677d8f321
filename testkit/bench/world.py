"""`companion bench world`: seeded random flights through the stub, judged by the worst case.

Each flight is one draw of ``testkit.bench.world_draw`` (airframe, map, start, config, map
updates, wind, load; ``draw_flight(seed, k)``) flown by ``companion run --map FILE --config
FILE`` against ``sitl-stub --lockstep`` (``--airframe NAME`` or ``--vehicle FILE`` for a random
frame, ``--wind``, ``--gusts``), with the map file replaced atomically at the drawn vehicle
times (the wall time of the survey's start plus vehicle time / ``--speed``) and, for some
flights, a CPU hog process beside it. Judged by the project's own goals (``judge``): exit 0
and verdict pass, no failsafe, tracking RMSE <= 0.05 m and max <= 0.25 m over the survey, no
climb more than 0.3 m above the highest altitude the draw asks for, nothing NaN in the logs;
an invalid draw must be refused with exit 2 and one line on stderr. The worst flights are
printed with the command that flies each again alone (``--seed S --only K``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.maps.publish import write_atomically
from testkit.bench.world_draw import Draw, draw_flight, map_bytes, updated_map
from testkit.launch import CompanionProcess, StubProcess

__all__ = ["GOALS", "add_arguments", "fly", "flight_figures", "judge", "main"]

GOALS = {"rmse": 0.05, "max": 0.25, "climb": 0.3}
HOG = [sys.executable, "-c", "while True: pass"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--flights", type=int, default=20, help="how many random flights (default 20)")
    parser.add_argument("--seed", type=int, default=1, help="campaign seed (default 1)")
    parser.add_argument("--only", type=int, action="append", metavar="K",
                        help="fly only flight K of the campaign (repeatable): the reproducer")
    parser.add_argument("--speed", type=float, default=20.0, help="stub speed cap, x real time (default 20)")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")
    parser.add_argument("--worst", type=int, default=5, help="how many worst flights to print (default 5)")


def _finite_json(text: str) -> bool:
    """True when a JSON text holds no NaN / Infinity literal."""
    bad = []
    json.loads(text, parse_constant=lambda c: bad.append(c))
    return not bad


def flight_figures(log_dir: Path, ceiling_m: float) -> dict:
    """Figures of one flight's log folder: report fields, the climb above ``ceiling_m`` over
    the flight in OFFBOARD, the highest target altitude, and whether anything is NaN."""
    out = {"report": None, "climb": None, "target_top": None, "nan": []}
    rp = log_dir / "report.json"
    if rp.is_file():
        text = rp.read_text()
        out["report"] = json.loads(text)
        if not _finite_json(text):
            out["nan"].append("report.json")
    ticks = log_dir / "ticks.npz"
    if ticks.is_file():
        with np.load(ticks) as d:
            streaming = d["streaming"].reshape(-1) > 0.5
            for name in d.files:
                a = d[name]
                rows = a[streaming] if a.shape[:1] == streaming.shape else a
                if a.dtype.kind == "f" and not np.all(np.isfinite(rows)):
                    out["nan"].append(f"ticks.{name}")
            if streaming.any():
                out["climb"] = float(np.nanmax(-d["position"][streaming, 2]) - ceiling_m)
                out["target_top"] = float(np.nanmax(-d["target_position"][streaming, 2]))
    gt = log_dir / "ground_truth.npz"
    if gt.is_file():
        with np.load(gt) as d:
            out["nan"] += [f"ground_truth.{n}" for n in d.files if d[n].dtype.kind == "f" and not np.all(np.isfinite(d[n]))]
    return out


def judge(draw: Draw, code: int, stderr: str, figures: dict) -> list[str]:
    """What the flight did wrong by the project's goals (empty: it met them all)."""
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
    if draw.invalid is not None:
        if code == 2 and len(lines) == 1:
            return []
        return [f"invalid input ({draw.invalid}) not refused cleanly: exit {code}, {len(lines)} stderr lines"]
    if code == 2:
        return ["refused a valid draw: " + (lines[-1] if lines else "no message")]
    problems = [] if code == 0 else [f"exit {code}" + (f": {lines[-1][:160]}" if lines else "")]
    r = figures.get("report") or {}
    if not r:
        return problems + ["no report.json"]
    verdict = str(r.get("verdict"))
    if verdict != "pass":
        problems.append(f"verdict {verdict}")
    if r.get("failsafes"):
        problems.append(f"{len(r['failsafes'])} failsafe(s)")
    for key, name in (("rmse", "tracking_rmse_m"), ("max", "max_tracking_error_m")):
        v = r.get(name)
        if v is None or not v <= GOALS[key]:
            problems.append(f"{key} {v if v is None else round(v, 3)} m > {GOALS[key]}")
    climb = figures.get("climb")
    if climb is None or not climb <= GOALS["climb"]:
        problems.append(f"climb {climb if climb is None else round(climb, 3)} m > {GOALS['climb']}")
    if figures.get("nan"):
        problems.append("NaN in " + ", ".join(figures["nan"][:4]))
    return problems


def fly(draw: Draw, folder: Path, speed: float, timeout_s: float = 300.0) -> dict:
    """Fly one draw; its exit status, stderr, figures, problems and wall time."""
    comp_args, stub_args = draw.write(folder)
    log_dir = folder / "log"
    log_dir.mkdir(parents=True, exist_ok=True)
    watched = Path(comp_args[1])
    hog = subprocess.Popen(HOG, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL) if draw.load else None
    rng = np.random.default_rng([draw.seed, draw.k, 7])
    t0 = time.monotonic()
    code, stderr = -1, ""
    try:
        with StubProcess(speed, True, stub_args, log_file=log_dir / "ground_truth.npz",
                         output=folder / "stub.out") as stub:
            with CompanionProcess(["--url", stub.companion_url, "--log-dir", str(log_dir), *comp_args]) as comp:
                started = comp.wait_for_line("survey for up to", 120.0) if draw.update_times else None
                current = draw.umap
                for t, kind in zip(draw.update_times, draw.update_kinds):
                    if started is None:
                        break
                    time.sleep(max(0.0, started + t / speed - time.time()))
                    current = updated_map(current, kind, rng)
                    write_atomically(watched, map_bytes(current, draw.grid_res))
                code = comp.wait(timeout_s)
                stderr = comp.stderr
    except RuntimeError as exc:  # the stub refused the drawn airframe or wind
        stderr = f"{exc}: {(folder / 'stub.out').read_text().strip()[-300:]}"
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
    figures = flight_figures(log_dir, draw.ceiling_m)
    return {"code": code, "stderr": stderr, "figures": figures, "problems": judge(draw, code, stderr, figures),
            "wall_s": time.monotonic() - t0}


def _badness(res: dict) -> float:
    """Sort key of the worst flights: a failed flight first, then its largest goal ratio."""
    r = res["figures"].get("report") or {}
    ratios = [(r.get(n) or 0.0) / GOALS[k] for k, n in (("rmse", "tracking_rmse_m"), ("max", "max_tracking_error_m"))]
    ratios.append(max(0.0, res["figures"].get("climb") or 0.0) / GOALS["climb"])
    return (1000.0 if res["problems"] else 0.0) + max(ratios)


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def main(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    if not 1 <= args.flights <= 10_000:
        raise InputError(f"--flights must be within 1..10000, got {args.flights}")
    ks = sorted(set(args.only)) if args.only else list(range(args.flights))
    if any(k < 0 for k in ks):
        raise InputError(f"--only: flight numbers start at 0, got {min(ks)}")
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-world-"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"world: {len(ks)} random flight(s) of seed {args.seed} at {args.speed:g}x lockstep, logs in {out}",
          file=sys.stderr)
    head = (f"{'k':>4} {'airframe':<16}{'map':<14}{'sensor':<11}{'updates':<10}{'wind':<9}{'load':<4}"
            f"{'exit':>5}{'RMSE m':>8}{'max m':>7}{'climb m':>8}  problems")
    print(head)
    print("-" * len(head))
    results = []
    for k in ks:
        draw = draw_flight(args.seed, k)
        res = fly(draw, out / f"flight-{k:04d}", args.speed)
        r = res["figures"].get("report") or {}
        results.append((k, draw, res))
        print(f"{k:>4} {draw.label():<68}{res['code']:>5}{_fmt(r.get('tracking_rmse_m'), '.3f'):>8}"
              f"{_fmt(r.get('max_tracking_error_m'), '.3f'):>7}{_fmt(res['figures'].get('climb'), '+.3f'):>8}  "
              + ("; ".join(res["problems"]) or "ok"), flush=True)
    flown = [(k, d, r) for k, d, r in results if d.invalid is None and r["code"] != 2]
    worst = {key: max((r["figures"]["report"].get(name) or 0.0 for _, _, r in flown if r["figures"].get("report")),
                      default=None) for key, name in (("rmse", "tracking_rmse_m"), ("max", "max_tracking_error_m"))}
    worst["climb"] = max((r["figures"]["climb"] for _, _, r in flown if r["figures"].get("climb") is not None),
                         default=None)
    failed = [(k, d, r) for k, d, r in results if r["problems"]]
    print(f"{len(results) - len(failed)}/{len(results)} flights meet every goal ({len(flown)} flown, "
          f"{sum(d.invalid is not None for _, d, _ in results)} invalid draws); worst RMSE "
          f"{_fmt(worst['rmse'], '.3f')} m, worst max {_fmt(worst['max'], '.3f')} m, worst climb "
          f"{_fmt(worst['climb'], '+.3f')} m")
    print(f"goals: exit 0, verdict pass, no failsafe, RMSE <= {GOALS['rmse']} m, max <= {GOALS['max']} m, at most "
          f"{GOALS['climb']} m above the drawn altitude, nothing NaN; an invalid draw refused with exit 2 and one line")
    print("worst flights:")
    for k, draw, res in sorted(results, key=lambda x: -_badness(x[2]))[: args.worst]:
        print(f"  {k}: {'; '.join(res['problems']) or 'ok'} ({draw.label().strip()})  "
              f"reproduce: companion bench world --seed {args.seed} --only {k}")
    return 0 if not failed else 1


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
