"""`companion bench vehicles`: every stub airframe x the thesis's flight tests, default config.

Issue 11: the companion must fly any PX4 multicopter without retuning. Each airframe of
``sitl-stub --list-airframes`` (hover thrust 0.10-0.75, mass 0.3-3 kg, attitude time constants
0.05-0.20 s) flies the thesis scenarios 1-4 with ``companion run`` and the DEFAULT config
(``vehicle.hover_thrust`` 0.49 whatever the frame) against ``sitl-stub --lockstep --airframe``.
Per flight: tracking RMSE and max error over the survey (report.json), the peak altitude above
the mission altitude over the whole flight in OFFBOARD (ticks), the range of the thrust sent,
where the hover thrust came from, failsafes and the exit status. ``--identification both``
flies every row twice, with the follower's in-flight identification on (default) and off, to
show what it buys. Goals: RMSE <= 0.05 m and max <= 0.25 m on every frame, never more than
0.3 m above the mission altitude, no failsafes, exit 0.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.scenario import builtin_path, load_scenario
from sitl_stub.airframes import airframe_names
from testkit.launch import fly_scenario
from companion.live.progress import track

SCENARIOS = ("test1_circle", "test2_spiral", "test3_six_near_a", "test4_random15")
GOALS = {"rmse": 0.05, "max": 0.25, "climb": 0.3}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--airframe", action="append", help="only these airframes (repeatable; default all)")
    parser.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these (repeatable)")
    parser.add_argument("--identification", choices=("on", "off", "both"), default="both",
                        help="the follower's inner-loop identification (default: both, side by side)")
    parser.add_argument("--speed", type=float, default=50.0, help="stub speed cap, x real time (default 50)")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")


def flight_figures(log_dir: Path, report: dict | None, altitude_m: float) -> dict:
    """The row's figures from a flight's report and ticks (None where the flight left none)."""
    r = report or {}
    out = {"rmse": r.get("tracking_rmse_m"), "max": r.get("max_tracking_error_m"),
           "hover_source": r.get("hover_source") or "-", "failsafes": len(r.get("failsafes") or []),
           "climb": None, "thrust": None}
    ticks = log_dir / "ticks.npz"
    if ticks.is_file():
        with np.load(ticks) as d:
            streaming = d["streaming"].reshape(-1) > 0.5
            if streaming.any():
                up = -d["position"][streaming, 2]
                out["climb"] = float(up.max() - altitude_m)
                th = d["thrust"].reshape(-1)[streaming]
                out["thrust"] = (float(th.min()), float(th.max()))
    return out


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def _meets(row: dict, code: int) -> bool:
    return (code == 0 and row["failsafes"] == 0
            and row["rmse"] is not None and row["rmse"] <= GOALS["rmse"]
            and row["max"] is not None and row["max"] <= GOALS["max"]
            and row["climb"] is not None and row["climb"] <= GOALS["climb"])


def main(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    frames = args.airframe or airframe_names()
    unknown = sorted(set(frames) - set(airframe_names()))
    if unknown:
        raise InputError(f"--airframe {unknown[0]}: unknown (known: {', '.join(airframe_names())})")
    scenarios = args.scenario or list(SCENARIOS)
    modes = ("on", "off") if args.identification == "both" else (args.identification,)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-vehicles-"))
    out.mkdir(parents=True, exist_ok=True)
    (out / "identify_off.yaml").write_text("follower:\n  identify: false\n")
    n = len(frames) * len(scenarios) * len(modes)
    print(f"vehicles: {len(frames)} airframe(s) x {len(scenarios)} scenario(s) x identification "
          f"{'/'.join(modes)} = {n} flights, lockstep, logs in {out}", file=sys.stderr)
    head = (f"{'airframe':<12}{'scenario':<18}{'ident':>6}{'exit':>5}{'RMSE m':>8}{'max m':>7}"
            f"{'climb m':>8}{'thrust range':>14}{'hover from':>17}{'fs':>4}")
    print(head)
    print("-" * len(head))
    worst = {m: {"rmse": 0.0, "max": 0.0, "climb": -np.inf, "ok": 0} for m in modes}
    k = 0
    for frame in track(frames, "airframes"):
        for name in scenarios:
            path = builtin_path("scenarios", f"{name}.yaml")
            altitude = load_scenario(path).config.mission.altitude_m
            for mode in modes:
                k += 1
                print(f"  [{k}/{n}] {frame} {name} identification {mode} ...", file=sys.stderr, flush=True)
                extra = ["--config", str(out / "identify_off.yaml")] if mode == "off" else []
                log_dir = out / f"{frame}-{name}-{mode}"
                run = fly_scenario(path, log_dir, speed=args.speed, companion_args=extra,
                                   stub_args=["--airframe", frame])
                row = flight_figures(log_dir, run.report, altitude)
                ok = _meets(row, run.returncode)
                w = worst[mode]
                w["ok"] += ok
                for key in ("rmse", "max", "climb"):
                    w[key] = max(w[key], np.inf if row[key] is None else row[key])
                thrust = "n/a" if row["thrust"] is None else f"{row['thrust'][0]:.2f}-{row['thrust'][1]:.2f}"
                print(f"{frame:<12}{name:<18}{mode:>6}{run.returncode:>5}{_fmt(row['rmse'], '.3f'):>8}"
                      f"{_fmt(row['max'], '.3f'):>7}{_fmt(row['climb'], '+.3f'):>8}{thrust:>14}"
                      f"{row['hover_source']:>17}{row['failsafes']:>4}" + ("" if ok else "   <- misses a goal"),
                      flush=True)
    per_mode = len(frames) * len(scenarios)
    for mode in modes:
        w = worst[mode]
        print(f"identification {mode}: {w['ok']}/{per_mode} flights meet every goal; worst RMSE "
              f"{w['rmse']:.3f} m, worst max {w['max']:.3f} m, worst climb {w['climb']:+.3f} m")
    print(f"goals: RMSE <= {GOALS['rmse']} m, max <= {GOALS['max']} m, at most {GOALS['climb']} m above "
          "the mission altitude, no failsafe, exit 0")
    return 0 if all(worst[m]["ok"] == per_mode for m in modes) else 1


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
