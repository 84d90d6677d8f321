"""`companion plan`: plan waypoints over a map without a vehicle.

Writes to ``--out``: ``waypoints.csv`` (``x, y, state``: north, east in metres and the state
that produced each waypoint), ``score.csv`` (the surveillance score against path length: over
the waypoint discs (SPEC §1, thesis), over the straight path between them, and the upper bound)
and ``plan.png`` (the map, maxima, waypoints by state, B-spline path, spiral ellipses, score).
With a ``sensor:`` section in ``--config`` (issue 15) the plan uses that model and
``score.csv`` gains ``model_score``: the expected detected mass of the path with the model
(``path_score`` stays the disc score, for comparison with today's figures).
Without ``--map`` the built-in default map (the thesis's six-near-Gaussian map) is used.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.resources
import math
import sys
from pathlib import Path

import numpy as np

from companion.config import PlannerConfig, load_config
from companion.errors import InputError
from companion.live.progress import bar
from companion.cli.maparg import add_home_argument, is_georeferenced, parse_home, read_map
from companion.maps import load_map

PROGRESS_EVERY = 200  # waypoints between progress lines on stderr
MAX_WAYPOINTS = 200_000
SCORE_SAMPLES = 400


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--map", metavar="FILE", help="map file (YAML mixture or grid); default: the built-in map")
    parser.add_argument("--start", metavar="X,Y", help="start (north,east) in metres, e.g. --start=-9,9; default: the map's lower corner")
    parser.add_argument("--out", metavar="DIR", required=True, help="folder for waypoints.csv, score.csv, plan.png")
    parser.add_argument("--budget", metavar="METRES", type=float, default=200.0, help="path length to plan (default 200)")
    parser.add_argument("--config", metavar="FILE", help="companion YAML config (its planner section is used)")
    parser.add_argument("--mode", choices=("thesis", "coverage"), help="planning mode (overrides the config)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    add_home_argument(parser)


def _default_map_path():
    return importlib.resources.files("companion.configs") / "maps" / "default.yaml"


def _parse_start(text: str | None, bounds) -> tuple[float, float]:
    if text is None:
        return (float(bounds[0]), float(bounds[2]))
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
    except ValueError:
        raise InputError(f"--start: expected X,Y (two numbers, north,east in metres), got {text!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InputError(f"--start: expected finite numbers, got {text!r}")
    if not (bounds[0] <= x <= bounds[1] and bounds[2] <= y <= bounds[3]):
        raise InputError(
            f"--start: ({x:g}, {y:g}) is outside the map bounds "
            f"[{bounds[0]:g}, {bounds[1]:g}] x [{bounds[2]:g}, {bounds[3]:g}]"
        )
    return x, y


def _planner_config(args) -> PlannerConfig:
    cfg = load_config(args.config).planner
    if args.mode is not None:
        cfg = dataclasses.replace(cfg, mode=args.mode)
    return cfg


def _sensor(args, cfg: PlannerConfig):
    """The configured sensor model (issue 15) at its survey altitude; None for the disc."""
    from companion.sensor.build import build_sensor

    full = load_config(args.config)
    if full.sensor.model == "disc":
        return None
    try:
        return build_sensor(full.sensor, cfg.sensor_radius_m, full.mission.altitude_m)
    except ValueError as exc:
        raise InputError(f"{args.config}: {exc}") from None


def plan_waypoints(umap, cfg: PlannerConfig, start, budget: float, progress=None, sensor=None):
    """Run the generator (with the ``sensor`` model, default the disc of the config) until
    the path is ``budget`` metres long or it is done.

    Returns ``(points (N, 2), states, generator)``.
    """
    from companion.planner.waypoints import WaypointGenerator

    gen = WaypointGenerator(umap, cfg, start=start, footprint=sensor)
    pts, states = [], []
    length = 0.0
    while len(pts) < MAX_WAYPOINTS:
        wp = gen.next_waypoint()
        if pts:
            length += math.hypot(*(wp.xy - pts[-1]))
        pts.append(wp.xy)
        states.append(wp.state)
        if progress is not None and len(pts) % PROGRESS_EVERY == 0:
            progress(len(pts), length)
        if length >= budget or gen.done:
            break
    return np.array(pts).reshape(-1, 2), states, gen


def score_table(umap, pts: np.ndarray, radius: float, sensor=None) -> dict[str, np.ndarray]:
    """Score against path length at up to ``SCORE_SAMPLES`` waypoints: waypoint discs (SPEC §1,
    thesis), the straight path between waypoints, and the upper bound; with a ``sensor`` model
    also ``model_score``, the expected detected mass of the path with it (issue 15)."""
    from companion.evaluation.metrics import CoverageRaster, score_curve, upper_bound

    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]) if len(pts) else np.zeros(0)
    idx = np.unique(np.linspace(0, len(pts) - 1, min(len(pts), SCORE_SAMPLES)).round().astype(int))
    raster = CoverageRaster(umap, radius)
    discs = np.empty(idx.shape)
    done = 0
    for k, i in enumerate(idx):
        raster.stamp_points(pts[done : i + 1])
        done = i + 1
        discs[k] = raster.covered_fraction()
    lengths = cum[idx]
    out = {
        "length_m": lengths,
        "waypoint_score": discs,
        "path_score": np.asarray(score_curve(umap, pts, radius, lengths), dtype=float),
        "upper_bound": np.asarray(upper_bound(umap, lengths, radius), dtype=float),
    }
    if sensor is not None:
        out["model_score"] = np.asarray(CoverageRaster(umap, sensor).score_curve(pts, lengths), dtype=float)
    return out


def main(args: argparse.Namespace) -> int:
    if not (math.isfinite(args.budget) and args.budget > 0):
        raise InputError(f"--budget: expected a positive number of metres, got {args.budget:g}")
    cfg = _planner_config(args)
    if args.map is None:
        with importlib.resources.as_file(_default_map_path()) as p:
            umap = load_map(p)
    else:
        if not Path(args.map).exists() and not Path(args.map).is_symlink():  # a FIFO or folder: load_map says so
            raise InputError(f"--map: {args.map}: no such file")
        umap = read_map(args.map, None, args.home, say=None if args.quiet else (lambda m: print(m, file=sys.stderr)))
    start = _parse_start(args.start, umap.bounds)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out: cannot create {out} ({exc.strerror or exc})") from exc

    budget_bar = bar("plan: metres of the budget", int(math.ceil(args.budget)), tty=False if args.quiet else None)

    def progress(n, length):
        if budget_bar.live:
            budget_bar.set(min(length, args.budget), f"plan: {n} waypoints")
        elif not args.quiet:
            print(f"plan: {n} waypoints, {length:.1f} / {args.budget:g} m", file=sys.stderr, flush=True)

    sensor = _sensor(args, cfg)
    pts, states, gen = plan_waypoints(umap, cfg, start, args.budget, progress, sensor)
    budget_bar.close()
    with open(out / "waypoints.csv", "w", encoding="utf-8") as f:
        f.write("x,y,state\n")
        for (x, y), s in zip(pts, states):
            f.write(f"{x:.6f},{y:.6f},{s}\n")
    table = score_table(umap, pts, cfg.sensor_radius_m, sensor)
    cols = list(table)
    with open(out / "score.csv", "w", encoding="utf-8") as f:
        f.write(",".join(cols) + "\n")
        for row in zip(*(table[c] for c in cols)):
            f.write(",".join(f"{v:.6f}" for v in row) + "\n")

    from companion.planner.peaks import local_maxima
    from companion.evaluation.plots import plot_plan

    spirals = [sp for k in range(gen.num_maps) for sp in gen.spirals(k)]
    method = cfg.coverage_method if cfg.mode == "coverage" else cfg.method
    plot_plan(
        umap,
        pts,
        states,
        out / "plan.png",
        spirals=spirals,
        maxima=local_maxima(umap)[0],
        score_lengths=table["length_m"],
        scores={"waypoint discs": table["waypoint_score"], "path": table["path_score"], "upper bound": table["upper_bound"]},
        title=f"companion plan ({cfg.mode} mode, {method}), start ({start[0]:g}, {start[1]:g})",
    )
    length = float(table["length_m"][-1]) if len(pts) > 1 else 0.0
    print(
        f"{len(pts)} waypoints, {length:.1f} m, {len(spirals)} spirals{' (done)' if gen.done else ''}; "
        f"score: waypoint discs {table['waypoint_score'][-1]:.3f}, path {table['path_score'][-1]:.3f}"
        + (f"; expected detected with {sensor!r}: {table['model_score'][-1]:.3f}" if sensor is not None else "")
    )
    written = [out / "waypoints.csv", out / "score.csv", out / "plan.png"]
    if args.map is not None and args.home is not None and is_georeferenced(args.map):
        from companion.geo.plan_export import export_plan

        written += export_plan(out, umap, pts, cfg.sensor_radius_m if sensor is None else sensor, parse_home(args.home),
                               properties={"length_m": length, "path_score": float(table["path_score"][-1]),
                                           "map": str(args.map), "mode": cfg.mode})
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0
