"""Time one `WaypointGenerator.next_waypoint()` (residual-map update included).

    python benchmarks/waypoints.py [--calls N] [--mode coverage|thesis]

Maps: the six-near-Gaussian mixture; a 100x100 grid of a 15-Gaussian thesis-protocol map on
[-15, 15]^2; the same map sampled 2000x2000 ("s", 1.5 cm cells: same path, 400x the cells);
and a 2000x2000 grid of such a map scaled to [-100, 100]^2 ("L", 0.1 m cells). Prints the median, p90, p99 and
max per call in milliseconds, and the path length planned. Calls that only hand out an
already computed intermediate waypoint (a long jump split at ``waypoint_spacing_m``) are
counted too: that is what the mission sees; the mean includes the rare expensive calls
(candidate search once per map, commits after a spiral). The goal (issue 4): median <= 1 ms,
independent of the grid's size.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from companion.config import PlannerConfig
from companion.maps import load_map
from companion.maps import GaussianMixture
from companion.planner.waypoints import WaypointGenerator


def protocol_grid(cells: int, extent: float, seed: int = 0):
    """15 equal-weight Gaussians over [-extent, extent]^2 (thesis protocol scaled), as a grid."""
    rng = np.random.default_rng(seed)
    s = extent / 10.0
    means = rng.uniform(-extent * 0.66, extent * 0.66, size=(15, 2))
    stds = np.sqrt(rng.uniform(1.0, 21.0, size=(15, 2))) * s
    gm = GaussianMixture.from_std(np.full(15, 1 / 15), means, stds, bounds=(-extent, extent, -extent, extent))
    return gm.discretize(2 * extent / (cells - 1))


def time_calls(umap, cfg: PlannerConfig, start, calls: int):
    gen = WaypointGenerator(umap, cfg, start=start)
    times, states = [], []
    length, last = 0.0, None
    for _ in range(calls):
        t0 = time.perf_counter()
        wp = gen.next_waypoint()
        times.append(time.perf_counter() - t0)
        states.append(wp.state)
        if last is not None:
            length += math.hypot(*(wp.xy - last))
        last = wp.xy
        if gen.done:
            break
    return np.array(times) * 1e3, np.array(states), length, gen.done


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--mode", choices=("coverage", "thesis"), default="coverage")
    args = ap.parse_args()
    cfg = PlannerConfig(mode=args.mode)
    cases = [
        ("six_near mixture", load_map("configs/maps/six_near.yaml"), (9.0, -9.0)),
        ("grid 100x100", protocol_grid(100, 15.0), (-14.0, -10.0)),
        ("grid 2000x2000 s", protocol_grid(2000, 15.0), (-14.0, -10.0)),  # the 100x100 map, finer
        ("grid 2000x2000 L", protocol_grid(2000, 100.0), (-95.0, -70.0)),  # a 200 m map, 0.1 m cells
    ]
    method = cfg.coverage_method if args.mode == "coverage" else cfg.method
    print(f"mode {args.mode}, method {method}, up to {args.calls} calls")
    print(f"{'map':18s} {'calls':>6s} {'p50 ms':>7s} {'mean ms':>7s} {'p90 ms':>7s} {'p99 ms':>7s} {'max ms':>7s} {'path m':>8s}")
    for name, umap, start in cases:
        t, states, length, done = time_calls(umap, cfg, start, args.calls)
        p50, p90, p99 = np.percentile(t, [50, 90, 99])
        print(
            f"{name:18s} {len(t):6d} {p50:7.3f} {t.mean():7.3f} {p90:7.3f} {p99:7.3f} {t.max():7.1f} {length:8.1f}"
            f"{'  (done)' if done else ''}"
        )
        per_state = ", ".join(
            f"{s} {np.median(t[states == s]):.3f} ({int((states == s).sum())})" for s in dict.fromkeys(states)
        )
        print(f"{'':18s} median by state (calls): {per_state}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
