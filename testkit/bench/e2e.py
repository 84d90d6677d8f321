"""`companion bench e2e`: the thesis's flight tests through the SITL stub, measured.

Each scenario of ``configs/scenarios`` is flown by ``companion run`` against ``sitl-stub
--lockstep`` in separate processes over loopback UDP. The table gives, per scenario, the
tracking RMSE and max error (survey, after the first convergence), the mean speed, the control
tick and pose-to-setpoint latency at p99, the surveillance score, and the real-time factor
(vehicle seconds per wall second while the companion ran), beside the goals.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from companion.errors import InputError
from testkit.launch import fly_scenario
from companion.scenario import builtin_path
from companion.live.progress import track

SCENARIOS = ("test1_circle", "test2_spiral", "test3_six_near_a", "test3_six_near_b", "test4_random15")
GOALS = {"rmse": 0.05, "speed_share": 0.9, "tick_p99_us": 1000.0, "latency_p99_us": 2000.0, "rtf": 20.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these (repeatable)")
    parser.add_argument("--backend", choices=("pymavlink", "mavsdk"), default="pymavlink")
    parser.add_argument("--speed", type=float, default=50.0, help="stub speed cap (x real time, default 50)")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def main(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    names = args.scenario or list(SCENARIOS)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-e2e-"))
    print(f"e2e: {len(names)} scenario(s), backend {args.backend}, lockstep, logs in {out}", file=sys.stderr)
    head = (f"{'scenario':<18}{'exit':>5}{'RMSE m':>8}{'max m':>7}{'speed':>7}{'tick p99':>10}"
            f"{'lat p99':>9}{'score':>7}{'RTF':>6}{'landed':>8}")
    print(head)
    print("-" * len(head))
    all_ok = True
    for name in track(names, "e2e flights"):
        print(f"  flying {name} ...", file=sys.stderr, flush=True)
        run = fly_scenario(builtin_path("scenarios", f"{name}.yaml"), out / name, backend=args.backend, speed=args.speed)
        r = run.report or {}
        score = (r.get("surveillance_score") or {}).get("trajectory")
        tick = (r.get("control_tick_us") or {}).get("p99")
        lat = (r.get("pose_to_setpoint_latency_us") or {}).get("p99")
        rmse, speed, rtf = r.get("tracking_rmse_m"), r.get("mean_speed_mps"), r.get("real_time_factor")
        ok = (
            run.returncode == 0
            and rmse is not None and rmse <= GOALS["rmse"]
            and speed is not None and speed >= GOALS["speed_share"] * 0.7
            and tick is not None and tick <= GOALS["tick_p99_us"]
            and lat is not None and lat <= GOALS["latency_p99_us"]
            and rtf is not None and rtf >= GOALS["rtf"]
            and r.get("landed") and r.get("disarmed")
        )
        all_ok &= bool(ok)
        print(
            f"{name:<18}{run.returncode:>5}{_fmt(rmse, '.3f'):>8}{_fmt(r.get('max_tracking_error_m'), '.3f'):>7}"
            f"{_fmt(speed, '.2f'):>7}{_fmt(tick, '.0f') + ' us':>10}{_fmt(lat, '.0f') + ' us':>9}"
            f"{_fmt(score, '.3f'):>7}{_fmt(rtf, '.0f') + 'x':>6}{str(bool(r.get('landed') and r.get('disarmed'))):>8}"
            + ("" if ok else "   <- misses a goal"),
            flush=True,
        )
    print(
        f"goals: RMSE <= {GOALS['rmse']} m, speed >= {GOALS['speed_share'] * 0.7:.2f} m/s, tick p99 <= 1 ms, "
        f"pose->setpoint p99 <= 2 ms, real-time factor >= {GOALS['rtf']:.0f}x"
    )
    return 0 if all_ok else 1


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
