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
from testkit.bench.sensor_models import BLIND_YAW_RAD, SENSORS, Scale, field_cases, scale_of, sensor_model
from companion.sensor import Camera, PoseSensor, altitude_for_budget, best_altitude, equal_area_disc, looks_of
from companion.sensor.lookahead import Centred, look_ahead, vehicle_path
from companion.live.progress import track

__all__ = ["SENSORS", "sensor_model", "run_sensor", "main_sensor", "Bench"]

METHODS = ("aware", "aware_peak", "aware_wmax", "aware_h0", "aware_fp", "blind", "blind_path", "lawnmower", "greedy", "ergodic")
FRACTIONS = (0.10, 0.25, 0.50, 1.00)


@dataclasses.dataclass(frozen=True)
class Bench:
    """One bench run's settings: the scale (altitude limits, slope), the ground speed the score
    assumes (m/s), the waypoint cap, and the aware plan's ring spacing (``swath`` or ``sweep``)."""

    scale: Scale
    speed: float
    cap: int = 200_000
    rings: str = "swath"

    @property
    def limits(self) -> tuple[float, float]:
        return self.scale.altitude_limits


def _policy(footprint, rings: str):
    """The aware plan's stop policy: ``policy_for``'s (revisits with ``looks: passes``) with
    the ring spacing ``rings``."""
    from companion.planner.coverage_policy import CoveragePolicy
    from companion.planner.revisit import RevisitPolicy

    return (RevisitPolicy if looks_of(footprint) == "passes" else CoveragePolicy)(ring_spacing=rings)


def _planner(umap, start, footprint, budget: float, cap: int, rings: str | None = None):
    """The coverage planner's path with ``footprint``; ``rings`` None: today's policy."""
    from companion.planner.waypoints import WaypointGenerator

    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    policy = None if rings is None else _policy(footprint, rings)
    gen = WaypointGenerator(umap, cfg, start=(float(start[0]), float(start[1])), footprint=footprint, policy=policy)
    return draw_path(gen, budget, cap)[0]


def _peak_planner(umap, start, sensor, budget: float, bench: Bench) -> np.ndarray:
    """``aware_peak``'s path (N, 3): north, east and the altitude planned at each waypoint."""
    from companion.planner.altitude_plan import AltitudePlan
    from companion.planner.waypoints import WaypointGenerator

    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    plan = AltitudePlan(sensor, bench.limits, max_slope=bench.scale.peak_slope, speed=bench.speed)
    gen = WaypointGenerator(umap, cfg, start=(float(start[0]), float(start[1])), footprint=sensor, altitude_plan=plan,
                            policy=_policy(sensor, bench.rings))
    wp = gen.next_waypoint()
    pts, length, idle, calls = [(*wp.xy, wp.altitude_m)], 0.0, 0, 1
    while length < budget and not gen.done and idle < 1000 and calls < bench.cap:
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


def _footprint_planner(umap, start, sensor, budget: float, bench: Bench) -> np.ndarray:
    """``aware_fp``: the planner plans the footprint's path (``Centred``: the camera's detection
    centroid under the planned point), the vehicle flies its trailer ``vehicle_path`` (the
    footprint its look-ahead ahead); a sensor without look-ahead is ``aware_h0``."""
    d = look_ahead(sensor) if isinstance(sensor, Camera) else 0.0
    if d <= 1e-3 * sensor.swath:
        return fly("aware_h0", umap, start, sensor, budget, bench)
    fpath = _planner(umap, start, Centred(sensor), 1.5 * budget, bench.cap, bench.rings)
    v = vehicle_path(fpath, d)
    return truncate_polyline(np.vstack([np.asarray(start, dtype=float)[None, :], v]), budget)


def flown_sensor(method: str, sensor, limits):
    """The model at the altitude ``method`` flies it: the best per metre within ``limits`` for
    ``aware_wmax`` (``aware`` chooses per map and budget: ``budget_altitudes``)."""
    if method == "aware_wmax" and isinstance(sensor, PoseSensor):
        return sensor.at_altitude(best_altitude(sensor, limits))
    return sensor


def budget_altitudes(umap, sensor, lengths, bench: Bench) -> list[float]:
    """``aware``'s altitude for each budget (``altitude_for_budget`` on the map's masses)."""
    if not isinstance(sensor, PoseSensor):
        return [sensor_altitude(sensor)] * len(lengths)
    raster = CoverageRaster(umap, sensor, sensor.swath / 10.0)
    return [altitude_for_budget(sensor, raster.mass, raster.cell_area, L, bench.limits, bench.speed) for L in lengths]


def sensor_altitude(sensor) -> float:
    return float(sensor.altitude_m) if isinstance(sensor, PoseSensor) else 0.0


def _aware_scores(umap, start, sensor, lengths, full, bench: Bench, cell) -> tuple[list[float], list[float]]:
    """``aware``: at each budget the plan flown at that budget's altitude, scored there."""
    hs = budget_altitudes(umap, sensor, lengths, bench)
    plans: dict[float, np.ndarray] = {}
    scores = []
    for h, L in zip(hs, lengths):
        flown = sensor.at_altitude(h) if isinstance(sensor, PoseSensor) else sensor
        if h not in plans:
            plans[h] = fly("aware_h0", umap, start, flown, full, bench)
        raster = CoverageRaster(umap, flown, min(cell, flown.swath / 10.0), speed=bench.speed)
        scores.append(float(raster.score_curve(plans[h], np.array([L]))[0]))
    return scores, hs


def fly(method: str, umap, start, sensor, budget: float, bench: Bench) -> np.ndarray:
    """``method``'s path (``blind_path`` flies ``blind``'s)."""
    if method in ("aware_wmax", "aware_h0"):
        return _planner(umap, start, flown_sensor(method, sensor, bench.limits), budget, bench.cap, bench.rings)
    if method == "aware_fp":
        return _footprint_planner(umap, start, sensor, budget, bench)
    if method in ("blind", "blind_path"):
        return _planner(umap, start, equal_area_disc(sensor), budget, bench.cap)
    if method == "lawnmower":
        return lawnmower(umap.bounds, start, sensor, budget)
    if method == "greedy":
        return greedy(umap, start, sensor, budget)
    if method == "ergodic":
        return ergodic(umap, start, sensor, budget)
    raise ValueError(f"unknown method {method!r}")


def flown_yaw(method: str) -> float | None:
    """The yaw a method's path is scored with: ``blind`` flies today's constant yaw (today's
    follower without a sensor ``yaw_mode`` holds ``follower.yaw_deg``); every other method,
    ``blind_path`` among them, the yaw along its path (None)."""
    return BLIND_YAW_RAD if method == "blind" else None


def run_sensor(cases, sensor, bench: Bench, log=None) -> list[dict]:
    """One record per (map, start): each method's score at the budgets."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    out = []
    n_runs = sum(len(s) for _, _, s in cases)
    for name, umap, starts in track(cases, "maps"):
        for start in starts:
            t0 = time.perf_counter()
            full = lawnmower_length(umap.bounds, start, sensor)
            lengths = np.array(FRACTIONS) * full
            cell = min(sensor.swath, flown_sensor("aware_wmax", sensor, bench.limits).swath) / 10.0
            rec = {"map": name, "start": [float(start[0]), float(start[1])], "full_length_m": full, "scores": {}}
            rec["scores"]["aware"], rec["aware_altitudes_m"] = _aware_scores(umap, start, sensor, lengths, full, bench, cell)
            paths: dict[str, np.ndarray] = {}
            for method in METHODS[1:]:
                peak = method == "aware_peak" and isinstance(sensor, PoseSensor)
                same = "blind" if method == "blind_path" else "aware_h0" if method == "aware_peak" else method
                if peak:
                    path = _peak_planner(umap, start, sensor, full, bench)
                elif same in paths:
                    path = paths[same]
                else:
                    path = paths[same] = fly(same, umap, start, sensor, full, bench)
                c = min(cell, sensor.at_altitude(bench.limits[0]).swath / 10.0) if peak else cell
                raster = CoverageRaster(umap, flown_sensor(method, sensor, bench.limits), c, speed=bench.speed)
                if peak:
                    rec["aware_peak_altitudes_m"] = [float(path[:, 2].min()), float(np.median(path[:, 2])),
                                                     float(path[:, 2].max())]
                rec["scores"][method] = raster.score_curve(path, lengths, yaw=flown_yaw(method)).tolist()
                rec.setdefault("length_m", {})[method] = polyline_length(path)
            out.append(rec)
            log(f"[{len(out)}/{n_runs}] {name} ({start[0]:+.1f}, {start[1]:+.1f}) {time.perf_counter() - t0:.1f}s "
                f"aware at {', '.join(f'{h:.1f}' for h in rec['aware_altitudes_m'])} m; @25%: "
                + " ".join(f"{m}={rec['scores'][m][1]:.3f}" for m in METHODS))
    return out


def _gain(a: float, b: float) -> float:
    return a / b - 1.0 if b > 0 else float("inf")


def summarize(records, sensor_name: str, sensor, bench: Bench, out=print) -> dict:
    """The table (mean score per method and budget) and the issue's goals (judged against
    ``blind``, today's system as it flies: the constant yaw; ``blind_path`` printed beside)."""
    chosen = flown_sensor("aware_wmax", sensor, bench.limits)
    hs = np.mean([r["aware_altitudes_m"] for r in records], axis=0)
    out(f"\nsensor {sensor_name} ({bench.scale.name} scale, rings {bench.rings}, {bench.speed:g} m/s), looks: "
        f"{looks_of(sensor)}: {sensor!r}; aware_wmax flies {chosen!r}; aware's altitudes (mean per budget) "
        f"{', '.join(f'{h:.2f}' for h in hs)} m; {len(records)} runs; expected detected mass / total mass (mean)")
    head = f"{'method':<11}" + "".join(f"{f'{int(100 * f)} %':>10}" for f in FRACTIONS)
    out(head)
    out("-" * len(head))
    means = {m: np.mean([r["scores"][m] for r in records], axis=0) for m in METHODS}
    for m in METHODS:
        out(f"{m:<11}" + "".join(f"{v:10.3f}" for v in means[m]))
    goals = {}
    camera = isinstance(sensor, Camera)
    for ref, what in (("blind", "today's constant yaw: the goal"), ("blind_path", "yaw along its path: generous")):
        gain = _gain(means["aware"][1], means[ref][1])
        goals[f"aware_vs_{ref}_gain@25%"] = float(gain)
        verdict = ("met" if gain >= 0.15 else "MISSED") if camera else "(goal for cameras only)"
        out(f"aware vs {ref} ({what}) at 25 %: {100 * gain:+.1f} % (>= +15 %): {verdict}")
    if any("aware_peak_altitudes_m" in r for r in records):
        a = np.array([r["aware_peak_altitudes_m"] for r in records if "aware_peak_altitudes_m" in r])
        out("aware_peak altitudes flown (mean of min / median / max per run): "
            + " / ".join(f"{v:.2f}" for v in a.mean(axis=0)) + " m")
    for k, f in enumerate(FRACTIONS):
        goals[f"aware_peak_vs_aware@{int(100 * f)}%"] = float(_gain(means["aware_peak"][k], means["aware"][k]))
    out("aware_peak vs aware: " + ", ".join(f"{int(100 * f)} % {100 * goals[f'aware_peak_vs_aware@{int(100 * f)}%']:+.1f} %"
                                           for f in FRACTIONS))
    for m in ("aware_peak", "aware_wmax", "aware_h0", "aware_fp"):
        for ref in ("blind", "blind_path"):
            g0 = _gain(means[m][1], means[ref][1])
            goals[f"{m}_vs_{ref}_gain@25%"] = float(g0)
        out(f"{m} vs blind / blind_path at 25 %: {100 * goals[f'{m}_vs_blind_gain@25%']:+.1f} % / "
            f"{100 * goals[f'{m}_vs_blind_path_gain@25%']:+.1f} %")
    for k, f in enumerate(FRACTIONS[:3]):
        for m in ("lawnmower", "greedy", "ergodic"):
            ok = bool(means["aware"][k] >= means[m][k])
            goals[f"aware>={m}@{int(100 * f)}%"] = ok
            out(f"  {int(100 * f):>3} % aware {means['aware'][k]:.3f} >= {m:<9} {means[m][k]:.3f}: {'met' if ok else 'MISSED'}")
    return {"means": {m: v.tolist() for m, v in means.items()}, "goals": goals}


def main_sensor(args, cases) -> int:
    """Run ``--sensor`` (a name or ``all``) at ``--scale`` (``thesis``: ``cases``; ``field``:
    ``sensor_models.field_cases``); prints the tables, writes ``sensor_<name>[_<rule>].json``
    (``sensor_field_...`` at field scale) to ``args.out``."""
    import json
    from pathlib import Path

    scale = scale_of(args.scale)
    bench = Bench(scale, scale.speed if args.speed is None else float(args.speed), args.waypoint_cap, args.rings)
    if scale.name == "field":
        cases = field_cases(args.seed, args.starts)
    names = SENSORS if args.sensor == "all" else (args.sensor,)
    if scale.name == "field":
        names = tuple(n for n in names if n != "range")
    looks = ("passes", "best") if args.looks == "both" else (args.looks,)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    tag = "" if scale.name == "thesis" else "field_"
    for name in names:
        for rule in looks if name != "disc" else ("best",):
            sensor = sensor_model(name, rule, scale.name)
            t0 = time.perf_counter()
            records = run_sensor(cases, sensor, bench)
            summary = summarize(records, name, sensor, bench)
            summary["runs"], summary["looks"], summary["scale"] = records, looks_of(sensor), scale.name
            path = out_dir / (f"sensor_{tag}{name}.json" if name == "disc" else f"sensor_{tag}{name}_{rule}.json")
            path.write_text(json.dumps(summary, indent=1))
            print(f"wrote {path} ({time.perf_counter() - t0:.0f} s)")
    return 0
