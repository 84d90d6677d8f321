"""`companion bench coverage`: the surveillance score (SPEC §1) of the planner against baselines.

Maps: the thesis's 6-near-Gaussian map (``configs/maps/six_near.yaml``) and the seeded Test 4
protocol maps (15 equal-weight Gaussians, ``testkit.bench.planner.protocol``) rebuilt on the
bounds [-15, 15]^2 (the thesis's starts reach 15). From each start every method flies the same
map at the same speed: the planner's two modes (``thesis``, ``coverage``; the polyline through
``WaypointGenerator``'s waypoints, no B-spline), the lawnmower, greedy and SMC ergodic
baselines. Path-length budgets are 10 %, 25 %, 50 % and 100 % of the lawnmower's full-coverage
length from that start; the score is the trajectory score (footprint radius ``r`` swept along
the path) of the first ``budget`` metres. All baselines are causal, so the first ``budget``
metres of one long run are the run with that budget. A planner that stops early (``done``)
keeps its score for the larger budgets. ``upper bound`` is the mass of the densest area
``2 r l + pi r^2`` (``companion.evaluation.metrics.upper_bound``).

Writes ``coverage.png`` (mean score against path length, as a share of the lawnmower's
length), ``coverage.csv`` (every run) and ``summary.json`` to ``--out``.

``--replan``: the planner's replan time instead (``testkit.bench.replan``, issue 12).
``--sensor MODEL``: issue 15, the sensor-aware plan against the sensor-blind one scored with a
sensor model (``testkit.bench.sensor_coverage``).
``--field-scorer``: the scorer at field scale instead (issue 19): ``CoverageRaster`` on a
1 km x 1 km 15-Gaussian map with a 40 m footprint at the default resolution (cells <= r/5),
scoring a 10 km path (goal <= 2 s), and with a 5 m footprint for scale.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from companion.evaluation.baselines import ergodic, greedy, lawnmower, lawnmower_length
from companion.config import PlannerConfig
from companion.maps import load_map
from companion.maps import GaussianMixture
from companion.evaluation.metrics import CoverageRaster, polyline_length, truncate_polyline
from companion.live.progress import track

FRACTIONS = (0.10, 0.25, 0.50, 1.00)
METHODS = ("thesis", "coverage", "lawnmower", "greedy", "ergodic")
PROTOCOL_BOUNDS = (-15.0, 15.0, -15.0, 15.0)
CURVE_POINTS = 41
SIX_NEAR = Path(__file__).resolve().parents[2] / "configs" / "maps" / "six_near.yaml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=2024, help="seed of the protocol maps and starts (default 2024)")
    parser.add_argument("--maps", type=int, default=4, help="protocol maps (default 4; the full protocol is 10)")
    parser.add_argument("--starts", type=int, default=5, help="starts per map (default 5; the full protocol is 25)")
    parser.add_argument("--full", action="store_true", help="the full protocol: 10 maps x 25 starts (about 3 min)")
    parser.add_argument("--radius", type=float, default=1.0, help="sensor footprint radius r in metres (default 1)")
    parser.add_argument("--no-six-near", action="store_true", help="skip the 6-near-Gaussian map")
    parser.add_argument("--out", type=Path, default=Path("bench-coverage"), help="output folder (default ./bench-coverage)")
    parser.add_argument(
        "--waypoint-cap", type=int, default=200_000, help="most next_waypoint() calls per planner run (default 200000)"
    )
    parser.add_argument("--replan", action="store_true", help="measure the replan time instead (issue 12)")
    parser.add_argument("--replans", type=int, default=60, help="with --replan: replans per mode and map")
    parser.add_argument("--field-scorer", action="store_true", help="time the scorer at field scale instead (issue 19)")
    parser.add_argument("--sensor", choices=("disc", "down", "forward", "range", "all"), default=None,
                        help="issue 15: the sensor-aware plan against the sensor-blind one with this sensor model")
    parser.add_argument("--speed", type=float, default=None,
                        help="with --sensor: ground speed (m/s) the score assumes (default the scale's: 0.7, field 8)")
    parser.add_argument("--scale", choices=("thesis", "field"), default="thesis",
                        help="with --sensor: the thesis's maps and models (default) or field-scale ones (issue 15)")
    parser.add_argument("--rings", choices=("swath", "sweep"), default="swath",
                        help="with --sensor: the aware plan's ring spacing: the swath or the effective sweep width")
    parser.add_argument("--seen", choices=("absolute", "share"), default="absolute",
                        help="with --sensor: the aware plan's seen tests on P (default) or on the share of one best look")
    parser.add_argument("--looks", choices=("passes", "best", "both"), default="both",
                        help="with --sensor: how looks add up in the score and the aware plan (default both, in turn)")


def field_scorer(repeats: int = 3) -> int:
    """Issue 19: score a 10 km path on a 1 km x 1 km map (40 m and 5 m footprints)."""
    rng = np.random.default_rng(19)
    b = (0.0, 1000.0, 0.0, 1000.0)
    gm = GaussianMixture.from_std(np.full(15, 1 / 15), rng.uniform(100, 900, (15, 2)), rng.uniform(40, 200, (15, 2)), bounds=b)
    t = np.linspace(0.0, 1.0, 4001)
    path = np.stack([500 + 400 * np.sin(2 * np.pi * 3 * t), 500 + 400 * np.sin(2 * np.pi * 5 * t + 0.3)], 1)
    path = truncate_polyline(np.vstack([path, path[::-1]]), 10_000.0)
    print(f"field-scale scorer: 1 km x 1 km map, {polyline_length(path):.0f} m path, best of {repeats}")
    print(f"{'footprint r':>11s} {'cells':>11s} {'raster s':>9s} {'stamp s':>8s} {'curve(41) s':>11s} {'total s':>8s} {'score':>6s}")
    worst = 0.0
    for r in (40.0, 5.0):
        best = None
        for _ in range(repeats):
            t0 = time.perf_counter()
            raster = CoverageRaster(gm, r)
            t1 = time.perf_counter()
            raster.stamp_path(path)
            t2 = time.perf_counter()
            CoverageRaster(gm, r).score_curve(path, np.linspace(0.0, 10_000.0, CURVE_POINTS))
            t3 = time.perf_counter()
            row = (t1 - t0, t2 - t1, t3 - t2, raster.covered_fraction())
            best = row if best is None or sum(row[:2]) < sum(best[:2]) else best
        shape = f"{raster.shape[0]}x{raster.shape[1]}"
        total = best[0] + best[1]
        if r == 40.0:
            worst = total
        print(f"{r:9.0f} m {shape:>11s} {best[0]:9.3f} {best[1]:8.3f} {best[2]:11.3f} {total:8.3f} {best[3]:6.3f}")
    print(f"goal: 40 m footprint scored in <= 2 s: {'met' if worst <= 2.0 else 'missed'} ({worst:.3f} s)")
    return 0


# -- the maps --------------------------------------------------------------------------------
def benchmark_maps(seed: int, n_maps: int, n_starts: int, six_near: bool = True):
    """[(name, map, starts (n, 2))]: six_near with seeded starts in its bounds, then the
    protocol maps on [-15, 15]^2 with their protocol starts."""
    from testkit.bench.planner import protocol

    out = []
    if six_near:
        gm = load_map(SIX_NEAR)
        b = gm.bounds
        rng = np.random.default_rng(seed + 1)
        starts = np.stack([rng.uniform(b[0], b[1], n_starts), rng.uniform(b[2], b[3], n_starts)], axis=1)
        out.append(("six_near", gm, starts))
    if n_maps > 0:
        maps, starts = protocol(seed, n_maps, n_starts, 15, False)
        for k, (gm, xs) in enumerate(zip(maps, starts)):
            gm = GaussianMixture(gm.weights, gm.means, gm.covariances, PROTOCOL_BOUNDS)
            out.append((f"protocol_{k}", gm, np.clip(xs, -15.0, 15.0)))
    return out


# -- the flyers ------------------------------------------------------------------------------
def planner_path(umap, start, mode: str, budget: float, radius: float, cap: int = 200_000):
    """The polyline through the waypoints of ``WaypointGenerator`` in ``mode`` until it is
    ``budget`` m long, the generator is ``done``, or it stops producing new waypoints."""
    from companion.planner.waypoints import WaypointGenerator

    config = dataclasses.replace(PlannerConfig(), mode=mode, sensor_radius_m=radius)
    gen = WaypointGenerator(umap, config, start=(float(start[0]), float(start[1])))
    return draw_path(gen, budget, cap)


def draw_path(gen, budget: float, cap: int = 200_000):
    """The polyline through ``gen``'s waypoints (a ``WaypointGenerator``) until it is
    ``budget`` m long, ``done``, stalled (1000 calls without a new point) or ``cap`` calls;
    returns it truncated to ``budget`` and what happened."""
    pts = [np.asarray(gen.next_waypoint().xy, dtype=float).reshape(2)]
    length, idle, calls = 0.0, 0, 1
    while length < budget and not gen.done and idle < 1000 and calls < cap:
        xy = np.asarray(gen.next_waypoint().xy, dtype=float).reshape(2)
        calls += 1
        step = math.hypot(*(xy - pts[-1]))
        if step == 0.0:
            idle += 1
            continue
        idle = 0
        pts.append(xy)
        length += step
    path = truncate_polyline(np.array(pts), budget)
    return path, {"waypoints": len(pts), "calls": calls, "done": bool(gen.done), "stalled": idle >= 1000}


def fly(method: str, umap, start, budget: float, radius: float, cap: int):
    """(path (N, 2), info) of ``method`` from ``start`` with a ``budget`` m path."""
    if method in ("thesis", "coverage"):
        return planner_path(umap, start, method, budget, radius, cap)
    if method == "lawnmower":
        return lawnmower(umap.bounds, start, radius, budget), {}
    if method == "greedy":
        return greedy(umap, start, radius, budget), {}
    if method == "ergodic":
        return ergodic(umap, start, radius, budget), {}
    raise ValueError(f"unknown method {method!r}")


# -- the run ---------------------------------------------------------------------------------
def run(cases, radius: float, cap: int, log=None) -> list[dict]:
    """Fly every method from every start of every map; one record per (map, start)."""
    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    records = []
    n_runs = sum(len(s) for _, _, s in cases)
    done = 0
    for name, umap, starts in track(cases, "maps"):
        for start in starts:
            t0 = time.perf_counter()
            full = lawnmower_length(umap.bounds, start, radius)
            rel = np.unique(np.concatenate([np.linspace(0.0, 1.0, CURVE_POINTS), FRACTIONS]))
            lengths = rel * full
            raster = CoverageRaster(umap, radius)
            rec = {
                "map": name,
                "start": [float(start[0]), float(start[1])],
                "full_length_m": full,
                "curve_fraction": rel.tolist(),
                "upper_bound": np.asarray(raster.upper_bound(lengths)).tolist(),
                "scores": {},
                "info": {},
            }
            timing = []
            for method in METHODS:
                t1 = time.perf_counter()
                path, info = fly(method, umap, start, full, radius, cap)
                raster.reset()
                rec["scores"][method] = raster.score_curve(path, lengths).tolist()
                info = dict(info, length_m=polyline_length(path), seconds=time.perf_counter() - t1)
                rec["info"][method] = info
                timing.append(f"{method} {info['seconds']:.1f}s")
            records.append(rec)
            done += 1
            at = {m: rec["scores"][m][int(np.searchsorted(rel, 0.25))] for m in METHODS}
            log(
                f"[{done}/{n_runs}] {name} start=({start[0]:+.1f}, {start[1]:+.1f}) L={full:.0f} m "
                f"{time.perf_counter() - t0:.1f}s ({', '.join(timing)}); @25%: "
                + " ".join(f"{m}={v:.2f}" for m, v in at.items())
            )
    return records


def _at(rec: dict, key: str, fraction: float) -> float:
    k = int(np.searchsorted(np.asarray(rec["curve_fraction"]), fraction - 1e-12))
    series = rec["upper_bound"] if key == "upper bound" else rec["scores"][key]
    return float(series[k])


def table(records, title: str, out=print) -> dict:
    """Mean (and min-max) trajectory score per method and budget; returns the means."""
    rows = list(METHODS) + ["upper bound"]
    out(f"\n{title} ({len(records)} runs): trajectory score, mean [min-max], r = {records[0].get('radius', 1.0):g} m")
    head = f"{'method':<13}" + "".join(f"{f'{int(100 * f)} %':>20}" for f in FRACTIONS)
    out(head)
    out("-" * len(head))
    means = {}
    for row in rows:
        vals = np.array([[_at(r, row, f) for f in FRACTIONS] for r in records])
        means[row] = vals.mean(axis=0).tolist()
        cells = "".join(
            f"{f'{m:.3f} [{lo:.2f}-{hi:.2f}]':>20}" for m, lo, hi in zip(vals.mean(0), vals.min(0), vals.max(0))
        )
        out(f"{row:<13}{cells}")
    ratio = np.array([_at(r, "coverage", 0.25) / _at(r, "upper bound", 0.25) for r in records])
    out(f"coverage / upper bound at 25 %: mean {ratio.mean():.3f} [min {ratio.min():.3f}, max {ratio.max():.3f}]")
    return means


def goals(records, out=print) -> dict:
    """The issue's goals: coverage >= every baseline and thesis at 10/25/50 %, and >= 70 % of
    the upper bound at 25 % (on the mean over runs; per-run wins are printed too)."""
    result = {}
    out("\nGoals (means over all runs; per-run wins in brackets)")
    for f in FRACTIONS[:3]:
        cov = np.array([_at(r, "coverage", f) for r in records])
        for other in METHODS:
            if other == "coverage":
                continue
            o = np.array([_at(r, other, f) for r in records])
            ok = bool(cov.mean() >= o.mean())
            wins = int((cov >= o - 1e-9).sum())
            result[f"coverage>={other}@{int(100 * f)}%"] = ok
            out(
                f"  {int(100 * f):>3} %  coverage {cov.mean():.3f} >= {other:<9} {o.mean():.3f}: "
                f"{'met' if ok else 'MISSED'} ({wins}/{len(records)} runs)"
            )
    ratio = np.mean([_at(r, "coverage", 0.25) / _at(r, "upper bound", 0.25) for r in records])
    result["coverage>=0.7*upper_bound@25%"] = bool(ratio >= 0.7)
    out(f"   25 %  coverage / upper bound {ratio:.3f} >= 0.70: {'met' if ratio >= 0.7 else 'MISSED'}")
    return result


def plot(records, path: Path) -> None:
    """Mean score against path length (share of the lawnmower's full length), per map group."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [("6 near Gaussians", [r for r in records if r["map"] == "six_near"])]
    groups.append(("Test 4 protocol maps, [-15, 15]^2", [r for r in records if r["map"] != "six_near"]))
    groups = [(t, g) for t, g in groups if g]
    fig, axes = plt.subplots(1, len(groups), figsize=(6.2 * len(groups), 4.6), squeeze=False)
    style = {"thesis": "C0", "coverage": "C3", "lawnmower": "C7", "greedy": "C2", "ergodic": "C1"}
    for ax, (title, recs) in zip(axes[0], groups):
        x = 100 * np.asarray(recs[0]["curve_fraction"])
        for m in METHODS:
            y = np.mean([r["scores"][m] for r in recs], axis=0)
            ax.plot(x, y, color=style[m], lw=2.2 if m == "coverage" else 1.4, label=m)
        ub = np.mean([r["upper_bound"] for r in recs], axis=0)
        ax.plot(x, ub, "k--", lw=1.2, label="upper bound")
        for f in FRACTIONS[:3]:
            ax.axvline(100 * f, color="0.85", lw=0.8, zorder=0)
        ax.set(xlabel="path length (% of the lawnmower's full-coverage length)", ylabel="covered mass / total mass")
        ax.set_title(f"{title} ({len(recs)} runs)", fontsize=10)
        ax.set_xlim(0, 100)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _write_csv(records, path: Path) -> None:
    lines = ["map,start_n,start_e,full_length_m,budget_pct,method,score"]
    for r in records:
        for f in FRACTIONS:
            for m in list(METHODS) + ["upper bound"]:
                lines.append(
                    f"{r['map']},{r['start'][0]:.3f},{r['start'][1]:.3f},{r['full_length_m']:.2f},"
                    f"{int(100 * f)},{m},{_at(r, m, f):.5f}"
                )
    path.write_text("\n".join(lines) + "\n")


def main(args: argparse.Namespace) -> int:
    from companion.errors import InputError

    if args.replan:
        from testkit.bench import replan

        return replan.main(args)
    if args.field_scorer:
        return field_scorer()
    if not args.radius > 0:
        raise InputError(f"--radius must be positive, got {args.radius}")
    n_maps, n_starts = (10, 25) if args.full else (args.maps, args.starts)
    if n_maps < 0 or n_starts < 1:
        raise InputError("--maps must be >= 0 and --starts >= 1")
    cases = benchmark_maps(args.seed, n_maps, n_starts, six_near=not args.no_six_near)
    if not cases:
        raise InputError("no maps to run (--maps 0 with --no-six-near)")
    if args.sensor is not None:
        from testkit.bench.sensor_coverage import main_sensor

        if args.speed is not None and not (math.isfinite(args.speed) and args.speed >= 0):
            raise InputError(f"--speed must be >= 0, got {args.speed}")
        return main_sensor(args, cases)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    records = run(cases, args.radius, args.waypoint_cap)
    for r in records:
        r["radius"] = args.radius
    summary = {"seed": args.seed, "radius_m": args.radius, "fractions": FRACTIONS, "tables": {}}
    six = [r for r in records if r["map"] == "six_near"]
    proto = [r for r in records if r["map"] != "six_near"]
    if six:
        summary["tables"]["six_near"] = table(six, "6-near-Gaussian map")
    if proto:
        summary["tables"]["protocol"] = table(proto, f"Test 4 protocol maps ({n_maps} maps x {n_starts} starts, seed {args.seed})")
    summary["tables"]["all"] = table(records, "All maps")
    summary["goals"] = goals(records)
    plot(records, out_dir / "coverage.png")
    _write_csv(records, out_dir / "coverage.csv")
    summary["runs"] = records
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=1))
    print(f"\nwrote {out_dir / 'coverage.png'}, coverage.csv, summary.json ({time.perf_counter() - t0:.0f} s)")
    return 0
