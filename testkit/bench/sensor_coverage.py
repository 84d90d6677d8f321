"""`companion bench coverage --sensor MODEL` (issue 15): the sensor-aware plan against the
sensor-blind one, both scored with the true sensor model (expected detected mass).

On the maps of ``testkit.bench.coverage`` (the 6-near-Gaussian map and the seeded protocol
maps), from each start: ``aware`` is the coverage-mode ``WaypointGenerator`` given the model
flown at the altitude ``altitude_for_budget`` chooses within ``ALTITUDE_LIMITS`` for the map
and that budget (residual map of detection probabilities, ring spacing from its footprint
width at that altitude); ``aware_wmax`` the same at the altitude of most detection per metre
(``best_altitude``, map- and budget-blind); ``aware_h0`` the same at the model's configured
altitude (no altitude decision); ``aware_peak`` the same planner with an altitude per peak
(``planner.altitude_plan.AltitudePlan`` within ``ALTITUDE_LIMITS``, slope ``PEAK_SLOPE``: its
path carries the altitude flown and is scored with the footprint at each point's altitude);
``blind`` is today's
planner with the disc of the same area as the footprint at the configured altitude; ``lawnmower`` has lanes
one footprint width apart; ``greedy`` and ``ergodic`` are the baselines. Every path is scored
with the model at the altitude it is flown (level, yaw along the path, at ``--speed``) on one
raster. Budgets are 10/25/50/100 % of the lawnmower's full length with the model's lanes at
the configured altitude.

Models (the thesis scale: maps of 20-30 m, the disc r = 1 m): ``disc`` (r = 1 m); ``down``
(camera 60x45 deg, mount 0 deg, at 1.5 m, detection half range 3 m, incidence exponent 1);
``forward`` (the same camera pitched 30 deg forward); ``range`` (gas sensor: r = 0.5 m,
p = 0.9, below 2 m, flown at 1 m).

``--looks``: how looks add up (``companion.sensor.looks``), in the score of every method and
in the aware planner's residual: ``passes`` (the default model: best look within a pass,
passes compounded), ``best`` (the best look of the flight: the earlier figures) or ``both``
(each in turn, the default). The disc is ``best`` either way.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from companion.config import PlannerConfig
from companion.evaluation.baselines import ergodic, greedy, lawnmower, lawnmower_length
from companion.evaluation.metrics import CoverageRaster, polyline_length, truncate_polyline
from testkit.bench.coverage import draw_path
from companion.sensor import (Camera, Detection, Disc, PoseSensor, RangeSensor, altitude_for_budget, best_altitude,
                              equal_area_disc, looks_of)
from companion.live.progress import track

__all__ = ["SENSORS", "sensor_model", "run_sensor", "main_sensor"]

SENSORS = ("disc", "down", "forward", "range")
METHODS = ("aware", "aware_peak", "aware_wmax", "aware_h0", "blind", "lawnmower", "greedy", "ergodic")
ALTITUDE_LIMITS = (0.5, 5.0)  # m: the survey altitudes the aware plan may choose from
FRACTIONS = (0.10, 0.25, 0.50, 1.00)
PEAK_SLOPE = 0.25  # m of climb per m flown, aware_peak


def sensor_model(name: str, looks: str = "passes"):
    """The bench's sensor models (module docstring) with ``looks`` (``passes`` or ``best``)."""
    det = Detection(p_max=1.0, half_range_m=3.0, incidence_exponent=1.0, max_useful_speed=2.0)
    if name == "disc":
        return Disc(1.0)
    if name == "down":
        return Camera(60.0, 45.0, 0.0, False, det, altitude_m=1.5, looks=looks)
    if name == "forward":
        return Camera(60.0, 45.0, 30.0, False, det, altitude_m=1.5, looks=looks)
    if name == "range":
        return RangeSensor(0.5, 2.0, Detection(p_max=0.9, max_useful_speed=1.0), altitude_m=1.0, looks=looks)
    raise ValueError(f"unknown sensor {name!r} (one of {', '.join(SENSORS)})")


def _planner(umap, start, footprint, budget: float, cap: int):
    from companion.planner.waypoints import WaypointGenerator

    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    gen = WaypointGenerator(umap, cfg, start=(float(start[0]), float(start[1])), footprint=footprint)
    return draw_path(gen, budget, cap)[0]


def _peak_planner(umap, start, sensor, budget: float, cap: int, speed: float) -> np.ndarray:
    """``aware_peak``'s path (N, 3): north, east and the altitude planned at each waypoint."""
    from companion.planner.altitude_plan import AltitudePlan
    from companion.planner.waypoints import WaypointGenerator

    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    plan = AltitudePlan(sensor, ALTITUDE_LIMITS, max_slope=PEAK_SLOPE, speed=speed)
    gen = WaypointGenerator(umap, cfg, start=(float(start[0]), float(start[1])), footprint=sensor, altitude_plan=plan)
    wp = gen.next_waypoint()
    pts, length, idle, calls = [(*wp.xy, wp.altitude_m)], 0.0, 0, 1
    while length < budget and not gen.done and idle < 1000 and calls < cap:
        wp = gen.next_waypoint()
        calls += 1
        step = float(np.hypot(*(np.asarray(wp.xy) - pts[-1][:2])))
        if step == 0.0:
            idle += 1
            continue
        idle = 0
        pts.append((*wp.xy, wp.altitude_m))
        length += step
    return truncate_polyline(np.array(pts, dtype=float), budget)


def flown_sensor(method: str, sensor):
    """The model at the altitude ``method`` flies it: the best per metre for ``aware_wmax``
    (``aware`` chooses per map and budget: ``budget_altitudes``)."""
    if method == "aware_wmax" and isinstance(sensor, PoseSensor):
        return sensor.at_altitude(best_altitude(sensor, ALTITUDE_LIMITS))
    return sensor


def budget_altitudes(umap, sensor, lengths, speed: float) -> list[float]:
    """``aware``'s altitude for each budget (``altitude_for_budget`` on the map's masses)."""
    if not isinstance(sensor, PoseSensor):
        return [sensor_altitude(sensor)] * len(lengths)
    raster = CoverageRaster(umap, sensor, sensor.swath / 10.0)
    return [altitude_for_budget(sensor, raster.mass, raster.cell_area, L, ALTITUDE_LIMITS, speed) for L in lengths]


def sensor_altitude(sensor) -> float:
    return float(sensor.altitude_m) if isinstance(sensor, PoseSensor) else 0.0


def _aware_scores(umap, start, sensor, lengths, full, cap, speed, cell) -> tuple[list[float], list[float]]:
    """``aware``: at each budget the plan flown at that budget's altitude, scored there."""
    hs = budget_altitudes(umap, sensor, lengths, speed)
    plans: dict[float, np.ndarray] = {}
    scores = []
    for h, L in zip(hs, lengths):
        flown = sensor.at_altitude(h) if isinstance(sensor, PoseSensor) else sensor
        if h not in plans:
            plans[h] = fly("aware_h0", umap, start, flown, full, cap)
        raster = CoverageRaster(umap, flown, min(cell, flown.swath / 10.0), speed=speed)
        scores.append(float(raster.score_curve(plans[h], np.array([L]))[0]))
    return scores, hs


def fly(method: str, umap, start, sensor, budget: float, cap: int) -> np.ndarray:
    if method in ("aware_wmax", "aware_h0"):
        return _planner(umap, start, flown_sensor(method, sensor), budget, cap)
    if method == "blind":
        return _planner(umap, start, equal_area_disc(sensor), budget, cap)
    if method == "lawnmower":
        return lawnmower(umap.bounds, start, sensor, budget)
    if method == "greedy":
        return greedy(umap, start, sensor, budget)
    if method == "ergodic":
        return ergodic(umap, start, sensor, budget)
    raise ValueError(f"unknown method {method!r}")


def run_sensor(cases, sensor, speed: float, cap: int, log=None) -> list[dict]:
    """One record per (map, start): each method's score at the budgets."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    out = []
    n_runs = sum(len(s) for _, _, s in cases)
    for name, umap, starts in track(cases, "maps"):
        for start in starts:
            t0 = time.perf_counter()
            full = lawnmower_length(umap.bounds, start, sensor)
            lengths = np.array(FRACTIONS) * full
            cell = min(sensor.swath, flown_sensor("aware_wmax", sensor).swath) / 10.0
            rec = {"map": name, "start": [float(start[0]), float(start[1])], "full_length_m": full, "scores": {}}
            rec["scores"]["aware"], rec["aware_altitudes_m"] = _aware_scores(umap, start, sensor, lengths, full, cap, speed, cell)
            for method in METHODS[1:]:
                peak = method == "aware_peak" and isinstance(sensor, PoseSensor)
                path = _peak_planner(umap, start, sensor, full, cap, speed) if peak else \
                    fly("aware_h0" if method == "aware_peak" else method, umap, start, sensor, full, cap)
                c = min(cell, sensor.at_altitude(ALTITUDE_LIMITS[0]).swath / 10.0) if peak else cell
                raster = CoverageRaster(umap, flown_sensor(method, sensor), c, speed=speed)
                if peak:
                    rec["aware_peak_altitudes_m"] = [float(path[:, 2].min()), float(np.median(path[:, 2])),
                                                     float(path[:, 2].max())]
                rec["scores"][method] = raster.score_curve(path, lengths).tolist()
                rec.setdefault("length_m", {})[method] = polyline_length(path)
            out.append(rec)
            log(f"[{len(out)}/{n_runs}] {name} ({start[0]:+.1f}, {start[1]:+.1f}) {time.perf_counter() - t0:.1f}s "
                f"aware at {', '.join(f'{h:.1f}' for h in rec['aware_altitudes_m'])} m; @25%: "
                + " ".join(f"{m}={rec['scores'][m][1]:.3f}" for m in METHODS))
    return out


def summarize(records, sensor_name: str, sensor, out=print) -> dict:
    """The table (mean score per method and budget) and the issue's goals."""
    chosen = flown_sensor("aware_wmax", sensor)
    hs = np.mean([r["aware_altitudes_m"] for r in records], axis=0)
    out(f"\nsensor {sensor_name}, looks: {looks_of(sensor)}: {sensor!r}; aware_wmax flies {chosen!r}; aware's altitudes "
        f"(mean per budget) {', '.join(f'{h:.2f}' for h in hs)} m; {len(records)} runs; expected detected mass / total mass (mean)")
    head = f"{'method':<11}" + "".join(f"{f'{int(100 * f)} %':>10}" for f in FRACTIONS)
    out(head)
    out("-" * len(head))
    means = {m: np.mean([r["scores"][m] for r in records], axis=0) for m in METHODS}
    for m in METHODS:
        out(f"{m:<11}" + "".join(f"{v:10.3f}" for v in means[m]))
    goals = {}
    gain = means["aware"][1] / means["blind"][1] - 1.0 if means["blind"][1] > 0 else float("inf")
    camera = isinstance(sensor, Camera)
    goals["aware_vs_blind_gain@25%"] = float(gain)
    verdict = ("met" if gain >= 0.15 else "MISSED") if camera else "(goal for cameras only)"
    out(f"aware vs blind at 25 %: {100 * gain:+.1f} % (goal >= +15 %): {verdict}")
    if any("aware_peak_altitudes_m" in r for r in records):
        a = np.array([r["aware_peak_altitudes_m"] for r in records if "aware_peak_altitudes_m" in r])
        out(f"aware_peak altitudes flown (mean of min / median / max per run): "
            + " / ".join(f"{v:.2f}" for v in a.mean(axis=0)) + " m")
    for k, f in enumerate(FRACTIONS):
        d = means["aware_peak"][k] / means["aware"][k] - 1.0 if means["aware"][k] > 0 else float("inf")
        goals[f"aware_peak_vs_aware@{int(100 * f)}%"] = float(d)
    out("aware_peak vs aware: " + ", ".join(f"{int(100 * f)} % {100 * goals[f'aware_peak_vs_aware@{int(100 * f)}%']:+.1f} %"
                                           for f in FRACTIONS))
    for m in ("aware_peak", "aware_wmax", "aware_h0"):
        g0 = means[m][1] / means["blind"][1] - 1.0 if means["blind"][1] > 0 else float("inf")
        goals[f"{m}_vs_blind_gain@25%"] = float(g0)
        out(f"{m} vs blind at 25 %: {100 * g0:+.1f} %")
    for k, f in enumerate(FRACTIONS[:3]):
        for m in ("lawnmower", "greedy", "ergodic"):
            ok = bool(means["aware"][k] >= means[m][k])
            goals[f"aware>={m}@{int(100 * f)}%"] = ok
            out(f"  {int(100 * f):>3} % aware {means['aware'][k]:.3f} >= {m:<9} {means[m][k]:.3f}: {'met' if ok else 'MISSED'}")
    return {"means": {m: v.tolist() for m, v in means.items()}, "goals": goals}


def main_sensor(args, cases) -> int:
    """Run ``--sensor`` (a name or ``all``) on ``cases``; prints the tables, writes
    ``sensor_<name>.json`` to ``args.out``."""
    import json
    from pathlib import Path

    names = SENSORS if args.sensor == "all" else (args.sensor,)
    looks = ("passes", "best") if args.looks == "both" else (args.looks,)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in names:
        for rule in looks if name != "disc" else ("best",):
            sensor = sensor_model(name, rule)
            t0 = time.perf_counter()
            records = run_sensor(cases, sensor, args.speed, args.waypoint_cap)
            summary = summarize(records, name, sensor)
            summary["runs"], summary["looks"] = records, looks_of(sensor)
            path = out_dir / (f"sensor_{name}.json" if name == "disc" else f"sensor_{name}_{rule}.json")
            path.write_text(json.dumps(summary, indent=1))
            print(f"wrote {path} ({time.perf_counter() - t0:.0f} s)")
    return 0
