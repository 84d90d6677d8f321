"""`companion bench planner`: the thesis's Test 4 / Test 5 protocol (SPEC §4), measured.

10 random maps of 15 equal-weight Gaussians (means uniform in [-10, 10]^2, per-axis variances
uniform in [1, 21]), 25 starts with ||x0||_inf <= 15 each, seeded. Every method runs from
every start on the continuous mixture and on its discretization (resolution 0.1 m). For each
method the table gives the mean and max iterations, the share of runs that end at a verified
local maximum (``companion.planner.verify``), and the median microseconds per iteration,
beside the thesis's Table 2.6 (fixed steps) and Table 2.7 (adaptive local steps) and the
figures SPEC §4 quotes for an independent implementation.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from companion.maps import GaussianMixture, GridMap, random_mixture
from companion.planner.hybrid import HybridOptimizer, maximize
from companion.planner.methods import hybrid_methods
from companion.planner.verify import check_local_maximum
from companion.live.progress import track

# (label, method, adaptive_local, thesis figure, SPEC independent figure)
ROWS = (
    ("Adaptive", "Adaptive", False, 75.9, 78.0),
    ("A+GD", "A+GD", False, 113.7, None),
    ("A+NE", "A+NE", False, 50.9, None),
    ("A+HB", "A+HB", False, 59.1, None),
    ("A+TM", "A+TM", False, 55.3, None),
    ("A+GD adaptive_local", "A+GD", True, 49.3, 36.0),
    ("A+NE adaptive_local", "A+NE", True, 50.3, 43.0),
    ("A+HB adaptive_local", "A+HB", True, 51.5, 49.0),
    ("A+TM adaptive_local", "A+TM", True, 52.8, 59.0),
    ("A+TRN (ours)", "A+TRN", False, None, None),
)
# A method registered in companion.planner.methods after these gets its row too.
ROWS += tuple((name, name, False, None, None) for name in hybrid_methods() if name not in {r[1] for r in ROWS})
GRID_RESOLUTION = 0.1
GRID_BOUNDS = (-20.0, 20.0, -20.0, 20.0)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=2024, help="seed of maps and starts (default 2024)")
    parser.add_argument("--maps", type=int, default=10, help="number of random maps (default 10)")
    parser.add_argument("--starts", type=int, default=25, help="starts per map (default 25)")
    parser.add_argument("--components", type=int, default=15, help="Gaussians per map (default 15)")
    parser.add_argument(
        "--std-protocol",
        action="store_true",
        help="draw standard deviations (not variances) uniform in [1, 21]: the harder reading",
    )
    parser.add_argument("--no-grid", action="store_true", help="skip the discrete (0.1 m) maps")
    parser.add_argument("--no-cost", action="store_true", help="skip the per-iteration cost figures")


def protocol(seed: int, n_maps: int, n_starts: int, n_components: int, std_protocol: bool):
    """The seeded maps and starts of the Test 4/5 protocol."""
    rng = np.random.default_rng(seed)
    maps, starts = [], []
    for _ in range(n_maps):
        if std_protocol:
            gm = random_mixture(n_components, rng, std_range=(1.0, 21.0), bounds=GRID_BOUNDS)
        else:
            gm = random_mixture(n_components, rng, bounds=GRID_BOUNDS)
        maps.append(gm)
        starts.append(rng.uniform(-15.0, 15.0, size=(n_starts, 2)))
    return maps, starts


def run_table(maps, starts, kind: str, out=print) -> dict:
    """Run every row's method from every start; print and return the figures."""
    surfaces = maps if kind == "continuous" else [gm.discretize(GRID_RESOLUTION) for gm in maps]
    radius = 0.05 if kind == "continuous" else 0.1
    figures = {}
    out(f"\n{kind} maps ({len(maps)} maps x {len(starts[0])} starts)")
    head = f"{'method':<22}{'mean it':>9}{'max it':>8}{'verified':>10}{'us/it':>8}{'thesis':>8}{'SPEC':>7}"
    out(head)
    out("-" * len(head))
    for label, method, adaptive_local, thesis, spec in track(ROWS, "methods"):
        iters, ok, cost = [], 0, []
        for gm, surface, xs in zip(maps, surfaces, starts):
            for x0 in xs:
                t0 = time.perf_counter()
                res = maximize(surface, x0, method, adaptive_local=adaptive_local)
                dt = time.perf_counter() - t0
                iters.append(res.iterations)
                cost.append(1e6 * dt / max(1, res.iterations))
                if res.converged and check_local_maximum(gm, res.x, radius).verified:
                    ok += 1
        n = len(iters)
        figures[label] = {
            "mean_iterations": float(np.mean(iters)),
            "max_iterations": int(max(iters)),
            "verified_share": ok / n,
            "us_per_iteration": float(statistics.median(cost)),
        }
        f = figures[label]
        out(
            f"{label:<22}{f['mean_iterations']:>9.1f}{f['max_iterations']:>8d}{100 * f['verified_share']:>9.1f}%"
            f"{f['us_per_iteration']:>8.1f}{thesis if thesis else '':>8}{spec if spec else '':>7}"
        )
    return figures


def _median_step_us(surface, x0, method: str, repeats: int = 2000) -> float:
    """Median wall time of one hybrid iteration near a peak (supervisor + step)."""
    opt = HybridOptimizer(surface, method, adaptive_local=True)
    samples = []
    opt.reset(x0)
    for _ in range(repeats):
        if opt.iteration > 60:
            opt.reset(x0)
        t0 = time.perf_counter_ns()
        opt.step()
        samples.append(time.perf_counter_ns() - t0)
    return statistics.median(samples) / 1000.0


def cost_figures(maps, out=print) -> dict:
    """Per-iteration cost of A+HB on a 15-component mixture, and on small and huge grids."""
    gm = maps[0]
    x0 = gm.means[0] + 1.0
    figures = {"A+HB 15-component mixture": _median_step_us(gm, x0, "A+HB")}
    single = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 2.0]])
    for n in (100, 2000):
        res = 20.0 / (n - 1)
        values = single.discretize(res, (-10.0, 10.0, -10.0, 10.0)).values
        grid = GridMap(values, (-10.0, -10.0), res)
        grid.source = single
        figures[f"A+HB {n}x{n} grid"] = _median_step_us(grid, np.array([1.0, 1.5]), "A+HB")
    out("\ncost of one iteration (median over 2000, supervisor + step)")
    for label, us in figures.items():
        out(f"  {label:<30}{us:8.1f} us")
    return figures


def main(args: argparse.Namespace) -> int:
    maps, starts = protocol(args.seed, args.maps, args.starts, args.components, args.std_protocol)
    what = "std devs" if args.std_protocol else "variances"
    print(
        f"Test 4/5 protocol: {args.maps} maps of {args.components} Gaussians, {what} in [1, 21], "
        f"{args.starts} starts with ||x0||_inf <= 15, seed {args.seed}"
    )
    print("thesis = Table 2.6 (fixed local steps) / Table 2.7 (adaptive_local); SPEC = its independent check")
    run_table(maps, starts, "continuous")
    if not args.no_grid:
        run_table(maps, starts, f"discrete ({GRID_RESOLUTION} m)")
    if not args.no_cost:
        cost_figures(maps)
    return 0


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
