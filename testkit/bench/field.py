"""`companion bench field`: field scale (issue 19), measured against the issue's goals.

1. **Flights**: each ``configs/scenarios/field_*.yaml`` (the Topanga Canyon GeoTIFF, 1 km x
   1 km, or its hot spots as a GeoJSON mixture, placed from the vehicle's own HOME_POSITION at
   connect; 60 m, 40 m footprint, 8 m/s;
   wind and airframe from the scenario's ``stub:`` section) is flown by ``companion run``
   against ``sitl-stub --lockstep`` in separate processes. Printed: tracking RMSE and max error,
   mean survey speed, each as a ratio to its goal (speed / (0.9 v_des), RMSE / 0.5 m, max / 2 m;
   a ratio <= 1 meets the RMSE and max goals, >= 1 the speed goal), the home's source and the
   projection error of the placement, the real-time factor.
2. **Plan**: ``WaypointGenerator`` (coverage mode) over the same 1 km^2 map until its path is
   as long as the lawnmower's full-coverage path (goal <= 5 s), and that path scored.
3. **Report**: ``companion report`` of the first flight (scores and figures, goal <= 10 s).
4. **Coverage** at the same scale: the planner's path, the lawnmower and the SMC ergodic
   baseline scored (trajectory score, footprint radius 20 m) at 25 %, 50 % and 100 % of the
   lawnmower's length.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.scenario import builtin_path
from mavwire.yamlsafe import load_yaml_file

SCENARIOS = ("field_topanga_wind", "field_topanga_calm", "field_topanga_hotspots")
GOALS = {"speed_share": 0.9, "rmse_m": 0.5, "max_m": 2.0, "plan_s": 5.0, "report_s": 10.0}
FRACTIONS = (0.25, 0.50, 1.00)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these (repeatable)")
    parser.add_argument("--duration", type=float, default=120.0, help="survey seconds per flight (default 120)")
    parser.add_argument("--speed", type=float, default=50.0, help="stub speed cap (x real time, default 50)")
    parser.add_argument("--no-flights", action="store_true", help="only the plan, report-free coverage figures")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")


def stub_arguments(scenario: Path, out: Path) -> list[str]:
    """``sitl-stub`` options from the scenario's ``stub:`` section (airframe, config)."""
    data, _ = load_yaml_file(scenario, str(scenario), kind="scenario")
    stub = (data or {}).get("stub") or {}
    if not isinstance(stub, dict):
        raise InputError(f"{scenario}: stub: expected a mapping (airframe, config)")
    args: list[str] = []
    if stub.get("airframe"):
        args += ["--airframe", str(stub["airframe"])]
    if stub.get("config"):
        import yaml

        path = out / "stub_config.yaml"
        path.write_text(yaml.safe_dump(stub["config"]))
        args += ["--config", str(path)]
    return args


def _v_des(scenario: Path) -> float:
    from companion.scenario import load_scenario

    return load_scenario(scenario).config.follower.v_des


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def flights(names, out: Path, duration: float, speed: float) -> tuple[bool, list]:
    from testkit.launch import fly_scenario

    head = (f"{'scenario':<24}{'exit':>5}{'RMSE m':>8}{'/0.5':>6}{'max m':>7}{'/2':>6}{'speed':>7}"
            f"{'/0.9v':>7}{'home from':>15}{'proj err m':>12}{'RTF':>6}")
    print(head)
    print("-" * len(head))
    ok_all, runs = True, []
    for name in names:
        path = builtin_path("scenarios", f"{name}.yaml")
        log_dir = out / name
        log_dir.mkdir(parents=True, exist_ok=True)
        print(f"  flying {name} ...", file=sys.stderr, flush=True)
        run = fly_scenario(path, log_dir, speed=speed, stub_args=stub_arguments(path, log_dir),
                           companion_args=["--duration", f"{duration:g}"], timeout_s=60.0 + 3.0 * duration + 600.0)
        runs.append(run)
        r = run.report or {}
        v_des = _v_des(path)
        rmse, mx, spd = r.get("tracking_rmse_m"), r.get("max_tracking_error_m"), r.get("mean_speed_mps")
        place = r.get("map_placement") or {}
        share = None if spd is None else spd / (GOALS["speed_share"] * v_des)
        ok = (run.returncode == 0 and rmse is not None and rmse <= GOALS["rmse_m"]
              and mx is not None and mx <= GOALS["max_m"] and share is not None and share >= 1.0)
        ok_all &= ok
        print(f"{name:<24}{run.returncode:>5}{_fmt(rmse, '.3f'):>8}{_fmt(rmse and rmse / GOALS['rmse_m'], '.2f'):>6}"
              f"{_fmt(mx, '.3f'):>7}{_fmt(mx and mx / GOALS['max_m'], '.2f'):>6}{_fmt(spd, '.2f'):>7}"
              f"{_fmt(share, '.2f'):>7}{str((place.get('home') or {}).get('source')):>15}"
              f"{_fmt(place.get('max_projection_error_m'), '.1e'):>12}{_fmt(r.get('real_time_factor'), '.0f') + 'x':>6}"
              + ("" if ok else "   <- misses a goal"), flush=True)
    print(f"goals: mean survey speed >= {GOALS['speed_share']:.0%} of v_des, RMSE <= {GOALS['rmse_m']} m, "
          f"max <= {GOALS['max_m']} m (ratios: speed >= 1, RMSE and max <= 1 meet them)")
    return ok_all, runs


def field_map():
    """The Topanga Canyon raster placed at its own centre (the stub's home in the scenarios)."""
    from companion.geo import Home
    from companion.geo.example import EXAMPLE_LAT_DEG, EXAMPLE_LON_DEG
    from companion.geo.vehicle_home import PendingMap

    umap, _ = PendingMap(builtin_path("geo", "topanga_canyon_risk.tif")).place(Home(EXAMPLE_LAT_DEG, EXAMPLE_LON_DEG))
    return umap


def plan_and_coverage(radius: float = 20.0) -> bool:
    from companion.evaluation.baselines import ergodic, lawnmower, lawnmower_length
    from companion.evaluation.metrics import score_curve
    from testkit.bench.coverage import planner_path

    umap = field_map()
    b = umap.bounds
    start = np.array([0.0, 0.0])
    full = lawnmower_length(b, start, radius)
    t0 = time.perf_counter()
    path, info = planner_path(umap, start, "coverage", full, radius)
    plan_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    lengths = [f * full for f in FRACTIONS]
    planner_scores = score_curve(umap, path, radius, lengths)
    score_s = time.perf_counter() - t0
    print(f"\nplan: {b[1] - b[0]:.0f} m x {b[3] - b[2]:.0f} m map, footprint {2 * radius:g} m, path {full / 1000:.1f} km"
          f" ({info['waypoints']} waypoints) in {plan_s:.2f} s (goal <= {GOALS['plan_s']:g} s: ratio"
          f" {plan_s / GOALS['plan_s']:.2f}); scored in {score_s:.2f} s")
    rows = {"coverage planner": planner_scores,
            "lawnmower": score_curve(umap, lawnmower(b, start, radius, full), radius, lengths),
            "ergodic (SMC)": score_curve(umap, ergodic(umap, start, radius, full, spacing=radius / 4), radius, lengths)}
    print(f"{'coverage (score)':<20}" + "".join(f"{f'{f:.0%} of L':>11}" for f in FRACTIONS))
    for name, scores in rows.items():
        print(f"{name:<20}" + "".join(f"{s:>11.3f}" for s in scores))
    return plan_s <= GOALS["plan_s"]


def report_time(log_dir: Path) -> bool:
    from companion.evaluation.report import write_report

    t0 = time.perf_counter()
    write_report(log_dir, plots=True)
    dt = time.perf_counter() - t0
    figures = sorted(p.name for p in log_dir.glob("*.png"))
    print(f"\nreport (scores and {len(figures)} figures) of {log_dir.name} in {dt:.2f} s"
          f" (goal <= {GOALS['report_s']:g} s: ratio {dt / GOALS['report_s']:.2f})")
    return dt <= GOALS["report_s"]


def main(args: argparse.Namespace) -> int:
    if not (args.speed > 0 and args.duration > 0):
        raise InputError(f"--speed and --duration must be positive, got {args.speed} and {args.duration}")
    names = args.scenario or list(SCENARIOS)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-field-"))
    ok = True
    if not args.no_flights:
        print(f"field: {len(names)} flight(s) of {args.duration:g} s survey, lockstep, logs in {out}", file=sys.stderr)
        ok, runs = flights(names, out, args.duration, args.speed)
        if runs and runs[0].report is not None:
            ok &= report_time(runs[0].log_dir)
    ok &= plan_and_coverage()
    return 0 if ok else 1


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
