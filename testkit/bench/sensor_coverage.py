"""`companion bench coverage --sensor MODEL [--scale thesis|field]` (issue 15): the
sensor-aware plan against the sensor-blind one, both scored with the true sensor model
(expected detected mass).

The maps and models of each scale are ``testkit.bench.sensor_models``'s (``thesis``: the maps
of ``testkit.bench.coverage``; ``field``: the Topanga Canyon raster and hot spots). From each
start: ``aware`` is the coverage-mode ``WaypointGenerator`` given the model flown at the
altitude ``altitude_for_budget`` chooses within the scale's limits for the map and that
budget (residual map of detection probabilities, ring spacing from its footprint at that
altitude); ``aware_wmax`` the same at the altitude of most detection per metre
(``best_altitude``, map- and budget-blind); ``aware_h0`` the same at the model's configured
altitude (no altitude decision); ``aware_peak`` the same planner with an altitude per peak
(``planner.altitude_plan.AltitudePlan``: its path carries the altitude flown and is scored
with the footprint at each point's altitude); ``aware_fp`` the same at the configured
altitude planning the *footprint's* path (``sensor.lookahead.Centred``), the vehicle flying
its trailer path (``vehicle_path``: the footprint its look-ahead ahead; a down camera has
none: ``aware_h0``). ``blind`` is today's planner with the disc of the same area as the
footprint at the configured altitude, flown as today's system flies it: level at that
altitude with the constant yaw of today's follower (no sensor ``yaw_mode``: ``fixed``,
``follower.yaw_deg`` = 0, north): a body-fixed camera looks one way whatever the path does.
``blind_path`` is the same path flown with the aware yaw rule (the yaw along the path): the
generous variant. ``lawnmower`` has lanes one footprint width apart; ``greedy`` and
``ergodic`` are the baselines. Every path but ``blind``'s is scored with the yaw along it, at
the altitude it is flown, at ``--speed`` (default the scale's), on one raster. Budgets are
10/25/50/100 % of the lawnmower's full length with the model's lanes at the configured
altitude.

``--rings swath|sweep``: the aware plans' spiral ring spacing, the footprint's geometric
width (default) or search theory's effective sweep width (``CoveragePolicy(ring_spacing)``).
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
from companion.sensor import (Camera, PoseSensor, altitude_for_budget, best_altitude, effective_width, equal_area_disc,
                              looks_of)
from companion.sensor.lookahead import Centred, look_ahead, vehicle_path
from companion.live.progress import track

__all__ = ["SENSORS", "sensor_model", "run_sensor", "main_sensor", "Bench"]

METHODS = ("aware", "aware_peak", "aware_wmax", "aware_h0", "aware_fp", "blind", "blind_path", "lawnmower", "greedy", "ergodic")
FRACTIONS = (0.10, 0.25, 0.50, 1.00)


@dataclasses.dataclass(frozen=True)
class Bench:
    """One bench run's settings: the scale (altitude limits, slope), the ground speed the score
    assumes (m/s), the waypoint cap, the aware plan's ring spacing (``swath`` or ``sweep``) and its "seen"
    tests (``share`` of one best look or ``absolute``: ``planner.seen``)."""

    scale: Scale
    speed: float
    cap: int = 200_000
    rings: str = "swath"
    seen: str = "absolute"

    @property
    def limits(self) -> tuple[float, float]:
        return self.scale.altitude_limits


def _policy(footprint, rings: str, seen: str = "absolute"):
    """The aware plan's stop policy: ``policy_for``'s (revisits with ``looks: passes``) with
    the ring spacing ``rings``."""
    from companion.planner.coverage_policy import CoveragePolicy
    from companion.planner.revisit import RevisitPolicy

    return (RevisitPolicy if looks_of(footprint) == "passes" else CoveragePolicy)(ring_spacing=rings, seen=seen)


def _planner(umap, start, footprint, budget: float, cap: int, rings: str | None = None, seen: str = "absolute"):
    """The coverage planner's path with ``footprint``; ``rings`` None: ``policy_for``'s policy."""
    from companion.planner.waypoints import WaypointGenerator

    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    policy = None if rings is None else _policy(footprint, rings, seen)
    gen = WaypointGenerator(umap, cfg, start=(float(start[0]), float(start[1])), footprint=footprint, policy=policy)
    return draw_path(gen, budget, cap)[0]


def _peak_planner(umap, start, sensor, budget: float, bench: Bench) -> np.ndarray:
    """``aware_peak``'s path (N, 3): north, east and the altitude planned at each waypoint."""
    from companion.planner.altitude_plan import AltitudePlan
    from companion.planner.waypoints import WaypointGenerator

    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    plan = AltitudePlan(sensor, bench.limits, max_slope=bench.scale.peak_slope, speed=bench.speed)
    gen = WaypointGenerator(umap, cfg, start=(float(start[0]), float(start[1])), footprint=sensor, altitude_plan=plan,
                            policy=_policy(sensor, bench.rings, bench.seen))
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
    fpath = _planner(umap, start, Centred(sensor), 1.5 * budget, bench.cap, bench.rings, bench.seen)
    v = vehicle_path(fpath, d)
    return truncate_polyline(np.vstack([np.asarray(start, dtype=float)[None, :], v]), budget)


def detection_bound(umap, sensor, lengths, bench: Bench, cell: float) -> list[float]:
    """Koopman's bound on the expected detected mass fraction of a path of each length (m): a
    metre flown at altitude ``h`` adds at most ``W(h)`` m^2 of detection probability to the
    ground (``W`` the effective sweep width; passes compound below their sum, ``1 - prod(1 -
    p_i) <= sum p_i``) and a point holds at most 1, so no plan detects more than the mass of
    the densest ``W_max L + area`` m^2 (``W_max`` at ``best_altitude`` within the limits, the
    area of one look there); the disc: ``2 r L + pi r^2``."""
    view = sensor
    if isinstance(sensor, PoseSensor):
        view = sensor.at(best_altitude(sensor, bench.limits, bench.speed), (0.0, 0.0, 0.0), bench.speed)
    w = effective_width(view)
    raster = CoverageRaster(umap, sensor, cell)
    cum = np.concatenate([[0.0], np.cumsum(np.sort(raster.mass.reshape(-1))[::-1])]) / raster.total_mass
    cells = (w * np.asarray(lengths, dtype=float) + float(view.area)) / raster.cell_area
    k = np.minimum(np.floor(cells).astype(np.intp), cum.size - 1)
    frac = np.where(k < cum.size - 1, cells - k, 0.0)
    return np.minimum(1.0, cum[k] + frac * (cum[np.minimum(k + 1, cum.size - 1)] - cum[k])).tolist()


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
        return _planner(umap, start, flown_sensor(method, sensor, bench.limits), budget, bench.cap, bench.rings, bench.seen)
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
            rec["bound"] = detection_bound(umap, sensor, lengths, bench, cell)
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
    out(f"\nsensor {sensor_name} ({bench.scale.name} scale, rings {bench.rings}, seen {bench.seen}, {bench.speed:g} m/s), looks: "
        f"{looks_of(sensor)}: {sensor!r}; aware_wmax flies {chosen!r}; aware's altitudes (mean per budget) "
        f"{', '.join(f'{h:.2f}' for h in hs)} m; {len(records)} runs; expected detected mass / total mass (mean)")
    head = f"{'method':<11}" + "".join(f"{f'{int(100 * f)} %':>10}" for f in FRACTIONS)
    out(head)
    out("-" * len(head))
    means = {m: np.mean([r["scores"][m] for r in records], axis=0) for m in METHODS}
    for m in METHODS:
        out(f"{m:<11}" + "".join(f"{v:10.3f}" for v in means[m]))
    bound = np.mean([r["bound"] for r in records], axis=0)
    out(f"{'bound':<11}" + "".join(f"{v:10.3f}" for v in bound) + "   (Koopman: the densest W_max L + area m^2)")
    goals = {"bound_vs_blind_gain@25%": float(_gain(bound[1], means["blind"][1])),
             "bound_vs_blind_path_gain@25%": float(_gain(bound[1], means["blind_path"][1]))}
    out(f"the most any plan can gain at 25 %: over blind {100 * goals['bound_vs_blind_gain@25%']:+.1f} %, "
        f"over blind_path {100 * goals['bound_vs_blind_path_gain@25%']:+.1f} %")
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
    return {"means": {m: v.tolist() for m, v in means.items()}, "bound": bound.tolist(), "goals": goals}


def main_sensor(args, cases) -> int:
    """Run ``--sensor`` (a name or ``all``) at ``--scale`` (``thesis``: ``cases``; ``field``:
    ``sensor_models.field_cases``); prints the tables, writes ``sensor_<name>[_<rule>].json``
    (``sensor_field_...`` at field scale) to ``args.out``."""
    import json
    from pathlib import Path

    scale = scale_of(args.scale)
    bench = Bench(scale, scale.speed if args.speed is None else float(args.speed), args.waypoint_cap, args.rings, args.seen)
    if scale.name == "field":
        cases = field_cases(args.seed, args.starts)
    names = SENSORS if args.sensor == "all" else (args.sensor,)
    if scale.name == "field":
        if args.sensor == "range":
            from companion.errors import InputError

            raise InputError("--sensor range has no field-scale model (a gas sensor flies low): use --scale thesis")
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
