"""Replan time (issue 12 item 2c): ``update_map(new, committed) + next_waypoint()``, measured.

Maps: the thesis's scenario maps (the six-near-Gaussian map of Test 3; the seeded 15-Gaussian
map of Test 4) and fresh 15-Gaussian random maps (the Test 4 protocol), on [-15, 15]^2. For each
mode, a generator flies a map for a random number of waypoints (20-300), then a new map arrives
with the last 3 waypoints as ``committed``; the time of ``update_map`` plus the first
``next_waypoint`` is one sample. Also printed: the slowest of the next 50 calls after each
replan (where the once-per-map work lands: the coverage policy's candidate points at its first
stop). Goal: p99 <= 20 ms. Wall-clock figures on a shared machine: noise of tens of per cent.

    python -m testkit.bench.replan [--replans N] [--seed S]
    companion bench coverage --replan        (the same)
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from companion.maps import GaussianMixture, random_mixture
from companion.planner import WaypointGenerator
from companion.planner.settings import PlannerConfig
from companion.live.progress import track

BOUNDS = (-15.0, 15.0, -15.0, 15.0)


def thesis_maps() -> list[tuple[str, object]]:
    from companion.maps import load_map

    six = load_map(Path(__file__).resolve().parents[2] / "configs" / "maps" / "six_near.yaml")
    gm = random_mixture(15, np.random.default_rng(4))
    test4 = GaussianMixture(gm.weights, gm.means, gm.covariances, BOUNDS)
    return [("six_near (Test 3)", six), ("random15 seed 4 (Test 4)", test4)]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--replans", type=int, default=60, help="replans per mode and map (default 60)")
    parser.add_argument("--seed", type=int, default=2024, help="seed of the random maps and flights")


def measure(old_map, new_maps, cfg: PlannerConfig, rng, replans: int):
    """Per replan: (update + next ms, slowest of the next 50 calls ms)."""
    out = []
    for k in range(replans):
        gen = WaypointGenerator(old_map, cfg, start=tuple(rng.uniform(-12, 12, 2)))
        flown = [gen.next_waypoint().xy for _ in range(int(rng.integers(20, 300)))]
        new = new_maps[k % len(new_maps)]
        t0 = time.perf_counter()
        gen.update_map(new, committed=flown[-3:])
        gen.next_waypoint()
        t1 = time.perf_counter()
        slow = 0.0
        for _ in range(50):
            a = time.perf_counter()
            gen.next_waypoint()
            slow = max(slow, time.perf_counter() - a)
        out.append(((t1 - t0) * 1e3, slow * 1e3))
    return np.array(out)


def main(args: argparse.Namespace) -> int:
    rng = np.random.default_rng(args.seed)
    randoms = [random_mixture(15, rng, bounds=BOUNDS) for _ in range(6)]
    cases = thesis_maps() + [("random15 (fresh)", randoms[0])]
    print(f"replan = update_map(new map, committed=last 3) + next_waypoint(); {args.replans} replans per row")
    print(f"{'mode':9s} {'map flown':26s} {'p50 ms':>7s} {'p99 ms':>7s} {'max ms':>7s}   next 50 calls: {'p99 ms':>7s} {'max ms':>7s}")
    worst = 0.0
    for mode in track(("thesis", "coverage"), "planner modes"):
        cfg = replace(PlannerConfig(), mode=mode)
        for name, umap in cases:
            others = [m for _, m in cases if m is not umap] + randoms[1:]
            t = measure(umap, others, cfg, rng, args.replans)
            p50, p99 = np.percentile(t[:, 0], [50, 99])
            s99 = np.percentile(t[:, 1], 99)
            worst = max(worst, p99)
            print(f"{mode:9s} {name:26s} {p50:7.2f} {p99:7.2f} {t[:, 0].max():7.2f}   {'':15s}{s99:7.2f} {t[:, 1].max():7.2f}")
    print(f"goal p99 <= 20 ms: {'met' if worst <= 20.0 else 'missed'} (worst row p99 {worst:.2f} ms)")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(ap)
    raise SystemExit(main(ap.parse_args()))
