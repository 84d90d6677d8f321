"""`companion bench updates --offline`: the after-update windows without the vehicle (issue 12).

The same comparison as the flights of ``testkit.bench.updates`` (``score_window``: the
committed prefix charged to the baselines, all scored on the new map's residual over the same
length), on the planner's waypoints instead of a flown trajectory, so that many seeds of
replacement maps can be compared in seconds: per scenario, kind of change and count, the
``WaypointGenerator`` plans over the scenario's map; every ``v_des * duration / (count + 1)``
metres a new map arrives (``next_map``) with the last 3 waypoints committed; the vehicle is at
the first of them, so the window is those waypoints (the prefix) and then the new plan, for one
period's length; the baselines obey the plan's turn limit at the prefix's end. Deterministic
for a seed list; no tracking figures (the flights give them).
"""

from __future__ import annotations

import math

import numpy as np

from companion.evaluation.metrics import densify_polyline, polyline_length, truncate_polyline
from companion.planner import WaypointGenerator
from companion.scenario import builtin_path, load_scenario

COMMITTED = 3
TIE_GAIN = 0.005  # a miss where all three gain less than this share of the map is a near-tie
TIE_SHARE = 0.99  # and so is one where the flown gain is at least this share of the best baseline's


def near_tie(w: dict) -> bool:
    """A missed window (``flown`` below ``greedy`` or ``ergodic``) that is a near-tie: all three
    gain under ``TIE_GAIN`` of the map, or the flown gain is within 1 % of the best baseline's.
    Reported apart; the goal stays flown >= both."""
    best = max(w["greedy"], w["ergodic"])
    return w["flown"] < best and (max(w["flown"], best) < TIE_GAIN or w["flown"] >= TIE_SHARE * best)


def _fly(gen: WaypointGenerator, wps: list, length: float) -> None:
    """Append waypoints until the plan is ``length`` m long (or the generator is done)."""
    total = polyline_length(np.array(wps))
    while total < length and not gen.done:
        wps.append(gen.next_waypoint().xy.copy())
        total += float(np.hypot(*(wps[-1] - wps[-2])))


def planner_windows(scenario: str, kind: str, count: int, seed: int, next_map, score_window) -> list[dict]:
    """The ``count`` windows of one planned flight (``next_map``, ``score_window`` from the bench)."""
    sc = load_scenario(builtin_path("scenarios", f"{scenario}.yaml"))
    rng = np.random.default_rng(seed)
    cfg = sc.config.planner
    radius = cfg.sensor_radius_m
    # the plan's turn limit (``updates.turn_limit``, not imported: that module imports this one)
    turn = {"max_turn": math.radians(cfg.replan_max_turn_deg), "step": cfg.waypoint_spacing_m or cfg.spiral_speed}
    period = sc.config.follower.v_des * sc.config.mission.duration_s / (count + 1)
    gen = WaypointGenerator(sc.umap, cfg, start=tuple(sc.start))
    wps = [gen.next_waypoint().xy.copy()]
    _fly(gen, wps, period)
    umap, out = sc.umap, []
    for _ in range(count):
        umap = next_map(kind, umap, rng)
        i0 = max(0, len(wps) - COMMITTED)
        gen.update_map(umap, committed=[tuple(p) for p in wps[i0:]])
        before, prefix, last = np.array(wps[: i0 + 1]), np.array(wps[i0:]), len(wps) - 1
        _fly(gen, wps, polyline_length(np.array(wps[: i0 + 1])) + period)
        rest = truncate_polyline(np.array(wps[last:]), max(0.0, period - polyline_length(prefix)))
        out.append(score_window(umap, radius, densify_polyline(before, 0.1), densify_polyline(prefix, 0.1),
                                densify_polyline(rest, 0.1), **turn))
    return out


def run(scenarios, kinds, counts, seeds, next_map, score_window) -> int:
    """Print per (scenario, kind, count) the windows met over ``seeds``, the missed ones that
    are near-ties (``near_tie``), the worst and median flown / best-baseline ratio; returns 0 if
    every window is met, else 1."""
    print(f"planner only (waypoints as the path), seeds {','.join(map(str, seeds))}")
    head = f"{'scenario':<18}{'maps':>10}{'windows met':>13}{'near-ties':>11}{'worst':>8}{'median':>8}"
    print(head)
    print("-" * len(head))
    ratios: list[float] = []
    ties = 0
    for scenario in scenarios:
        for kind in kinds:
            for count in counts:
                ws = [w for seed in seeds for w in planner_windows(scenario, kind, count, seed, next_map, score_window)]
                r = [w["flown"] / max(w["greedy"], w["ergodic"], 1e-12) for w in ws]
                tie = sum(near_tie(w) for w in ws)
                ratios += r
                ties += tie
                met = sum(x >= 1.0 for x in r)
                print(f"{scenario:<18}{f'{kind} x{count}':>10}{f'{met}/{len(r)}':>13}{tie:>11}{min(r):>8.2f}"
                      f"{float(np.median(r)):>8.2f}", flush=True)
    a = np.array(ratios)
    met = int((a >= 1.0).sum())
    print(f"windows: {met}/{a.size} at least as good as both baselines ({100.0 * met / a.size:.0f} %), flown/best "
          f"baseline worst {a.min():.2f}, 10th percentile {np.percentile(a, 10):.2f}, median {np.median(a):.2f}")
    print(f"missed: {a.size - met}, of which near-ties {ties} (all three gain < {100 * TIE_GAIN:g} % of the map, "
          f"or flown within {100 * (1 - TIE_SHARE):g} % of the best baseline); the goal stays flown >= both")
    return 0 if met == a.size else 1
