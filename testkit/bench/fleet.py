"""`companion bench fleet`: a fleet of 1, 2, 3 and 5 members on the thesis's random 15-Gaussian
maps (issue 18), flown as planner-level simulations (``testkit.bench.fleet_sim``: each member
flies its own plan's polyline at ``v_des`` = 0.7 m/s, no follower and no stub: stub flights
of 5 vehicles are too slow on this machine), talking through the in-memory bus with the real
messages, ledger, auction and policy.

Per map (the seeded Test 4 protocol maps on [-15, 15]^2, the first protocol start of each):
the single vehicle (the default coverage planner) flies 25 % of the lawnmower's full-coverage
length; its score ``S1`` at flight time ``T1``. A fleet of N starts 3 m apart around the same
start; *time ratio* = the time the fleet's union first scores ``S1``, over ``T1``. Goals (per
map: the worst case; the mean is printed too): 3 members <= 0.40, 5 members <= 0.25; beside
them what any allocation could reach from that start (``fleet_bound``): the mass-rate lower
bound and the tighter reach bound (no allocation does better), the best contiguous split of the
single vehicle's own path, a greedy oracle over chunks of its longer path and a lane oracle
(the lawnmower over the richest cells shared out in chunks) (allocations that reach ``S1``, with
full knowledge, no separation); the minimum
separation (3-D, with the altitude layers) >= 2 m, and the planned horizontal one (printed) too; a member killed at 0.25 T1: the two others cover >= 90
% of the mass it would have covered alone (its own share of the no-kill run after the kill),
flying on until they finish (at most 3 T1); fleet messages <= 5 kB/s per member (also with 20
% loss, 5 % duplicates and 5 % reordering).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from companion.errors import InputError
from companion.evaluation.baselines import lawnmower_length
from companion.evaluation.metrics import CoverageRaster
from companion.fleet.bus import MemoryHub
from companion.maps import GaussianMixture
from testkit.bench.fleet_bound import greedy_plans, lane_greedy, mass_rate_bound, reach_bound, split_bound, time_to_score
from testkit.bench.fleet_sim import simulate, spread_launch, spread_starts

SIZES = (1, 2, 3, 5)
BOUNDS = (-15.0, 15.0, -15.0, 15.0)
GOALS = {3: 0.40, 5: 0.25}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=2024, help="seed of the protocol maps (default 2024)")
    parser.add_argument("--maps", type=int, default=4, help="protocol maps (default 4)")
    parser.add_argument("--radius", type=float, default=1.0, help="sensor radius r, m (default 1)")
    parser.add_argument("--speed", type=float, default=0.7, help="v_des, m/s (default 0.7)")


def bench_maps(seed: int, n: int):
    from testkit.bench.planner import protocol

    maps, starts = protocol(seed, n, 1, 15, False)
    return [(GaussianMixture(g.weights, g.means, g.covariances, BOUNDS), np.clip(s[0], -15.0, 15.0))
            for g, s in zip(maps, starts)]


def _coverage_of(umap, radius, paths) -> np.ndarray:
    r = CoverageRaster(umap, radius)
    for p in paths:
        if len(p) >= 2:
            r.stamp_path(p)
    return r.coverage, r.mass


def _cut(times, xy, t0=None, t1=None) -> np.ndarray:
    keep = np.ones(len(times), dtype=bool)
    if t0 is not None:
        keep &= times >= t0
    if t1 is not None:
        keep &= times <= t1
    return xy[keep]


def kill_share(umap, radius, v, starts, T1) -> tuple[float, float]:
    """(share of the killed member's would-be mass the others covered by T1, by the end)."""
    t_kill = 0.25 * T1
    full = simulate(umap, starts, v=v, t_end=T1, radius=radius)
    tv, xv = full.paths[3]
    mine, mass = _coverage_of(umap, radius, [_cut(tv, xv, t0=t_kill)])
    rest = [full.paths[k][1] for k in (1, 2)] + [_cut(tv, xv, t1=t_kill)]
    others, _ = _coverage_of(umap, radius, rest)
    share = np.clip(mine - others, 0.0, 1.0)  # what only it would have covered
    want = float((share * mass).sum())
    out = []
    for t_end in (T1, 3.0 * T1):
        killed = simulate(umap, starts, v=v, t_end=t_end, radius=radius, kill={3: t_kill})
        cov, _ = _coverage_of(umap, radius, [p for _, p in killed.paths.values()])
        out.append(float((np.minimum(cov, share) * mass).sum()) / want if want > 0 else 1.0)
    return out[0], out[1]


def bounds_for(umap, radius, v, s0, single_path, long_path, S1, T1, n) -> tuple[float, ...]:
    """(mass-rate lower bound, reach lower bound, contiguous split, greedy oracle, lane oracle) as
    time ratios for ``n`` members."""
    st = spread_starts(s0, n, umap.bounds)
    lb = mass_rate_bound(CoverageRaster(umap, radius), st, v, S1, 3.0 * T1) / T1
    rb = reach_bound(CoverageRaster(umap, radius), st, v, S1, 3.0 * T1) / T1
    split = split_bound(single_path, st) / v / T1
    greedy = time_to_score(lambda: CoverageRaster(umap, radius), greedy_plans(umap, radius, long_path, st), v, S1,
                           3.0 * T1) / T1
    lanes = lane_greedy(lambda: CoverageRaster(umap, radius), umap, radius, st, v, S1, 3.0 * T1)[0] / T1
    return lb, rb, split, greedy, lanes


def main(args: argparse.Namespace) -> int:
    if args.maps < 1 or not args.radius > 0 or not args.speed > 0:
        raise InputError("--maps must be >= 1, --radius and --speed positive")
    t_wall = time.perf_counter()
    cases = bench_maps(args.seed, args.maps)
    rows: dict[int, list] = {n: [] for n in SIZES}
    bounds: dict[int, list] = {n: [] for n in SIZES if n > 1}
    kills, lossy = [], []
    spread: dict[int, list] = {n: [] for n in GOALS}
    print(f"companion bench fleet: {len(cases)} protocol maps (seed {args.seed}), r = {args.radius:g} m, "
          f"v = {args.speed:g} m/s, planner-level simulation (plan polylines at v, in-memory bus)")
    for k, (umap, s0) in enumerate(cases):
        T1 = 0.25 * lawnmower_length(umap.bounds, s0, args.radius) / args.speed
        single = simulate(umap, [s0], fleet=False, v=args.speed, t_end=T1, radius=args.radius)
        S1 = float(single.scores[-1])
        line = [f"map {k}: T1 {T1:.0f} s, S1 {S1:.3f};"]
        longer = simulate(umap, [s0], fleet=False, v=args.speed, t_end=2.0 * T1, radius=args.radius).paths[1][1]
        for n in bounds:
            bounds[n].append(bounds_for(umap, args.radius, args.speed, s0, single.paths[1][1], longer, S1, T1, n))
        for n in SIZES:
            r = simulate(umap, spread_starts(s0, n, umap.bounds), v=args.speed, t_end=T1, radius=args.radius,
                         stop_at_score=S1)
            tt = r.time_to(S1)
            ratio = (tt / T1) if tt is not None else float("nan")
            rows[n].append((ratio, r.min_3d_m, r.min_horizontal_m, max(r.bytes_per_s.values())))
            line.append(f"N={n} ratio {ratio:.3f}")
        for n in spread:  # launched apart, each with its own home (local frame) at its launch point
            st = spread_launch(s0, n, umap.bounds)
            r = simulate(umap, st, homes=st, v=args.speed, t_end=T1, radius=args.radius, stop_at_score=S1)
            tt = r.time_to(S1)
            spread[n].append(((tt / T1) if tt is not None else float("nan"), r.min_horizontal_m))
        hub = MemoryHub(loss=0.2, duplicate=0.05, reorder=0.05, seed=k)
        r = simulate(umap, spread_starts(s0, 3, umap.bounds), v=args.speed, t_end=T1, radius=args.radius,
                     hub=hub, stop_at_score=S1)
        tt = r.time_to(S1)
        lossy.append(((tt / T1) if tt is not None else float("nan"), max(r.bytes_per_s.values())))
        kills.append(kill_share(umap, args.radius, args.speed, spread_starts(s0, 3, umap.bounds), T1))
        line.append(f"lossy N=3 ratio {lossy[-1][0]:.3f}; kill {kills[-1][0]:.2f} / {kills[-1][1]:.2f}")
        print(" ".join(line), flush=True)
    print("\ntime ratio: the fleet's time to S1 over T1, mean over the maps where it reached S1 within T1 "
          "(reached: how many)")
    print("per map (time ratios): the fleet | what an allocation could reach from this start: lower bounds "
          "(mass rate; reach: a cell swept only once a member can be there), contiguous split of the single path, "
          "greedy oracle over its chunks, lane oracle (the richest cells' lawnmower shared out; no separation)")
    for n in bounds:
        for k, (row, b) in enumerate(zip(rows[n], bounds[n])):
            goal = GOALS.get(n)
            tag = "" if goal is None else ("  within the goal" if row[0] <= goal else "  beyond the goal")
            print(f"  N={n} map {k}: fleet {row[0]:.3f} | lower bound {b[0]:.3f}, reach bound {b[1]:.3f}, "
                  f"split {b[2]:.3f}, greedy {b[3]:.3f}, lanes {b[4]:.3f}{tag}")
    print(f"{'members':>7} {'time ratio mean [min-max] reached':>34} {'goal':>7} {'min sep 3-D m':>13} "
          f"{'min horiz. m':>12} {'max B/s':>8}")
    ok = True
    for n in SIZES:
        a = np.array(rows[n], dtype=float)
        goal = GOALS.get(n)
        within = int(np.count_nonzero(a[:, 0] <= goal)) if goal is not None else 0  # (nan: not within)
        met = "" if goal is None else ("met" if within == len(a) else "missed") + f" (per map: {within}/{len(a)} within)"
        ok &= not met.startswith("missed")
        reached = int(np.count_nonzero(~np.isnan(a[:, 0])))
        print(f"{n:7d} {np.nanmean(a[:, 0]):10.3f} [{np.nanmin(a[:, 0]):.3f}-{np.nanmax(a[:, 0]):.3f}] {reached}/{len(a)}"
              f"{'':2} {('<= %.2f ' % goal + met) if goal else '—':>13} {np.min(a[:, 1]) if n > 1 else float('nan'):13.2f} "
              f"{np.min(a[:, 2]) if n > 1 else float('nan'):12.2f} {np.max(a[:, 3]):8.0f}")
    for n, rs in spread.items():
        a = np.array(rs, dtype=float)
        print(f"spread launch (not the goal's arrangement), {n} members from {n} points round the centre, each "
              f"its own home: time ratio per map {' '.join(f'{x:.3f}' for x in a[:, 0])}, mean {np.nanmean(a[:, 0]):.3f}, "
              f"{int(np.count_nonzero(a[:, 0] <= GOALS[n]))}/{len(a)} maps within {GOALS[n]:.2f}; "
              f"min horizontal {np.min(a[:, 1]):.2f} m")
    la = np.array(lossy)
    ka = np.array(kills)
    seps = np.array([r[1] for n in SIZES if n > 1 for r in rows[n]])
    print(f"3 members, 20 % loss + 5 % dup + 5 % reorder: time ratio mean {np.nanmean(la[:, 0]):.3f} "
          f"[{np.nanmin(la[:, 0]):.3f}-{np.nanmax(la[:, 0]):.3f}], max {np.max(la[:, 1]):.0f} B/s per member")
    print(f"member 3 of 3 killed at 0.25 T1: the others covered {np.mean(ka[:, 0]):.2f} [{np.min(ka[:, 0]):.2f}-"
          f"{np.max(ka[:, 0]):.2f}] of its share by T1, {np.mean(ka[:, 1]):.2f} [{np.min(ka[:, 1]):.2f}-"
          f"{np.max(ka[:, 1]):.2f}] by the end (goal >= 0.90: {'met' if np.min(ka[:, 1]) >= 0.9 else 'missed'})")
    hor = np.array([r[2] for n in SIZES if n > 1 for r in rows[n]])
    print(f"minimum horizontal separation {hor.min():.2f} m (planned minimum 2 m: {'kept' if hor.min() >= 2.0 else 'broken'})")
    print(f"minimum 3-D separation {seps.min():.2f} m (goal >= 2 m: {'met' if seps.min() >= 2.0 else 'missed'}); "
          f"messages at most {max(np.max(np.array(rows[n])[:, 3]) for n in SIZES):.0f} B/s per member "
          f"(goal <= 5000: met if below)")
    print(f"wall time {time.perf_counter() - t_wall:.0f} s")
    return 0 if ok else 1
