"""`companion bench updates`: map updates in flight (issue 12), measured through the stub.

The thesis's scenarios 3 and 4 flown by ``companion run --map FILE`` against ``sitl-stub
--lockstep`` (capped at ``--speed``, so the vehicle clock runs at that many times the wall's and
the schedule below is kept), while this bench replaces FILE atomically (``companion.maps.publish``)
1, 3 and 10 times during the survey, evenly spread: with maps that move their mass elsewhere
(a new random mixture over the same bounds) and with maps of small changes (means moved by
~0.3 m, weights by +-10 %); and once with the simulated estimator publishing every 5 s
(``--estimator``). Per flight: the updates the companion took in against the changes made
(goal: exactly one per change), the tracking RMSE and max error over the survey (goals 0.05 m,
0.25 m), and per update a *window*, from the update to the next one (or the end), compared with
greedy and the ergodic baseline (goal: at least as well as both):

* the committed prefix: the flight from the update until it passes closest to the last of the
  ``COMMITTED`` waypoints handed to the follower before it (where the new plan starts; flown
  whatever the plan). Both baselines are charged it: each flies this same prefix, then its own
  path from the prefix's end for the rest of the window's flown length (``prior``: they know
  what the flight and the prefix covered), leaving along the prefix's heading and turning by
  at most the plan's ``replan_max_turn_deg`` per waypoint until lined up (``turn_limit``);
* the score: the covered-mass gain on the new map over everything flown before the update (the
  coverage the flight carries across maps), as a share of the new map's mass, for all three.

``--offline SEEDS`` flies nothing: the same windows on the planner's waypoints, for many seeds
of replacement maps (``testkit.bench.update_windows``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.evaluation.baselines import ergodic, greedy
from companion.evaluation.metrics import CoverageRaster, polyline_length
from companion.maps import GaussianMixture, random_mixture
from companion.maps.publish import write_atomically
from companion.scenario import builtin_path, load_scenario
from testkit.bench.update_windows import near_tie
from testkit.launch import CompanionProcess, StubProcess
from companion.live.progress import track

SCENARIOS = ("test3_six_near_a", "test4_random15")
COUNTS = (1, 3, 10)
KINDS = ("move", "small")
GOALS = {"rmse": 0.05, "max": 0.25}
COMMITTED = 3  # waypoints the worker hands a replan as committed (SurveyWorker._handed)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these (repeatable)")
    parser.add_argument("--counts", default="1,3,10", help="updates per flight (default 1,3,10)")
    parser.add_argument("--kinds", default="move,small,estimator", help="move, small, estimator")
    parser.add_argument("--speed", type=float, default=8.0, help="stub speed cap, x real time (default 8)")
    parser.add_argument("--seed", type=int, default=12, help="seed of the replacement maps")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")
    parser.add_argument("--offline", metavar="SEEDS", help="no flights: the windows on the planner's waypoints for "
                        "these seeds of replacement maps (e.g. 1-8 or 1,5,9; testkit.bench.update_windows)")


def mixture_yaml(gm: GaussianMixture) -> bytes:
    """The map file format of DESIGN.md for ``gm`` (full covariances)."""
    lines = ["type: gaussian_mixture", f"bounds: [{', '.join(repr(float(b)) for b in gm.bounds)}]", "components:"]
    for w, mu, cov in zip(gm.weights, gm.means, gm.covariances):
        c = [[repr(float(cov[0, 0])), repr(float(cov[0, 1]))], [repr(float(cov[1, 0])), repr(float(cov[1, 1]))]]
        lines.append(f"  - {{weight: {float(w)!r}, mean: [{float(mu[0])!r}, {float(mu[1])!r}], "
                     f"cov: [[{c[0][0]}, {c[0][1]}], [{c[1][0]}, {c[1][1]}]]}}")
    return ("\n".join(lines) + "\n").encode()


def next_map(kind: str, current: GaussianMixture, rng: np.random.Generator) -> GaussianMixture:
    """A replacement: ``move`` puts the mass elsewhere, ``small`` nudges the current map."""
    b = current.bounds
    if kind == "move":
        lo, hi = 0.7 * min(b[0], b[2]), 0.7 * max(b[1], b[3])
        return random_mixture(len(current.weights), rng, mean_range=(lo, hi), bounds=b)
    means = current.means + rng.normal(0.0, 0.3, size=current.means.shape)
    means = np.clip(means, [b[0], b[2]], [b[1], b[3]])
    weights = current.weights * rng.uniform(0.9, 1.1, size=current.weights.shape)
    return GaussianMixture(weights / weights.sum() * current.weights.sum(), means, current.covariances, bounds=b)


def turn_limit(cfg) -> dict:
    """``score_window``'s turn limit for planner config ``cfg``: the plan's own
    (``replan_max_turn_deg`` per waypoint, ``waypoint_spacing_m`` or ``spiral_speed`` apart)."""
    return {"max_turn": math.radians(cfg.replan_max_turn_deg), "step": cfg.waypoint_spacing_m or cfg.spiral_speed}


def residual_gain(umap, radius, before: np.ndarray, path: np.ndarray) -> float:
    """The share of ``umap``'s mass that ``path`` covers beyond what ``before`` covered (the
    score on the new map's residual: the coverage carried from before the update)."""
    r = CoverageRaster(umap, radius)
    if len(before):
        r.stamp_path(before)
    c0 = r.covered_mass()
    if len(path):
        r.stamp_path(path)
    return (r.covered_mass() - c0) / r.total_mass


def prefix_heading(before: np.ndarray, prefix: np.ndarray, chord: float = 0.3) -> np.ndarray | None:
    """The direction of travel at the prefix's end: the chord from the last point at least
    ``chord`` m back along the flight (``before`` then ``prefix``) to the end; None if none."""
    path = np.vstack([before, prefix]) if len(before) else np.asarray(prefix, dtype=float)
    if not len(path):
        return None
    d = path[-1] - path[::-1]
    far = np.nonzero(np.hypot(d[:, 0], d[:, 1]) >= chord)[0]
    return d[far[0]] if len(far) else None


def score_window(umap, radius, before: np.ndarray, prefix: np.ndarray, rest: np.ndarray,
                 max_turn: float | None = None, step: float = 1.0) -> dict:
    """After an update: the flown path (``prefix``, the committed path flown whatever the plan,
    then ``rest``, the new plan flown) against greedy and ergodic, each charged the same
    ``prefix`` and then flying its own path from its end for the rest of the same length, all
    scored by ``residual_gain`` on ``umap`` over ``before`` (everything flown before the update).
    ``max_turn`` (rad; None: no limit): the baselines leave the prefix's end along its heading
    (``prefix_heading``) and turn by at most that per ``step`` m waypoint until lined up, as the
    plan does."""
    flown = np.vstack([prefix, rest])
    length = polyline_length(flown)
    budget = max(0.0, length - polyline_length(prefix))
    prior = np.vstack([before, prefix])
    start = prefix[-1]
    heading = prefix_heading(before, prefix) if max_turn is not None else None
    turn = {"heading": heading, "max_turn": max_turn, "step": step} if heading is not None else {}
    out = {"length_m": length, "prefix_m": length - budget, "flown": residual_gain(umap, radius, before, flown)}
    for name, base in (("greedy", greedy), ("ergodic", ergodic)):
        path = base(umap, start, radius, budget, prior=prior, **turn) if budget > 0 else start[None, :]
        out[name] = residual_gain(umap, radius, before, np.vstack([prefix, path]))
    return out


def _window_scores(ticks: dict, t0: float, t1: float, committed: np.ndarray, umap, radius: float,
                   turn: dict) -> dict | None:
    """``score_window`` for the update taken at ``t0`` (the next at ``t1``): the prefix is the
    flight from ``t0`` to where it passes closest to the last ``committed`` waypoint (where the
    new plan starts), searched over the committed path's length plus a metre."""
    survey = ticks["surveying"] > 0.5
    xy = ticks["position"][:, :2]
    sel = survey & (ticks["t"] >= t0) & (ticks["t"] < t1)
    path = xy[sel]
    if len(path) < 10 or polyline_length(path) < 1.0:
        return None
    before = xy[survey & (ticks["t"] < t0)]
    k = 0
    if len(committed):
        reach = polyline_length(np.vstack([path[:1], committed])) + 1.0
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        n = max(1, int(np.searchsorted(s, reach, side="right")))
        k = int(np.argmin(np.hypot(*(path[:n] - committed[-1]).T)))
    return score_window(umap, radius, before, path[: k + 1], path[k:], **turn)


def fly_with_updates(scenario: str, kind: str, count: int, out: Path, speed: float,
                     rng: np.random.Generator) -> dict:
    """One flight; the changes made (vehicle time, map) and the companion's own record of them."""
    sc = load_scenario(builtin_path("scenarios", f"{scenario}.yaml"))
    duration = sc.config.mission.duration_s
    out.mkdir(parents=True, exist_ok=True)
    watched = out / "watched.yaml"
    write_atomically(watched, mixture_yaml(sc.umap))
    args = ["--map", str(watched), "--start", f"{sc.start[0]},{sc.start[1]}", "--log-dir", str(out / "log"),
            "--duration", str(duration)]
    if kind == "estimator":
        args += ["--estimator"]
    maps, changes = [sc.umap], []
    with StubProcess(speed, True, None, output=out / "stub.out") as stub:
        comp = CompanionProcess(["--url", stub.companion_url, *args])
        with comp:
            started = comp.wait_for_line("survey for up to", 120.0)
            if started is not None and kind != "estimator":
                for k in range(1, count + 1):
                    due = started + k * duration / (count + 1) / speed
                    time.sleep(max(0.0, due - time.time()))
                    maps.append(next_map(kind, maps[-1], rng))
                    write_atomically(watched, mixture_yaml(maps[-1]))
                    changes.append(k * duration / (count + 1))
            code = comp.wait(300.0)
    log = out / "log"
    report = json.loads((log / "report.json").read_text()) if (log / "report.json").is_file() else {}
    events = json.loads((log / "events.json").read_text()) if (log / "events.json").is_file() else []
    received = [e["t"] for e in events if e.get("kind") == "map" and e.get("message") == "new map received"]
    windows = []
    if kind != "estimator" and (log / "ticks.npz").is_file() and len(received) == len(changes):
        with np.load(log / "ticks.npz") as d:
            ticks = {k: d[k] if d[k].ndim > 1 and d[k].shape[1] > 1 else d[k].reshape(-1) for k in d.files}
        ends = received[1:] + [float(ticks["t"][-1])]
        radius = sc.config.planner.sensor_radius_m
        turn = turn_limit(sc.config.planner)
        wps = _handed_waypoints(log / "waypoints.csv")
        for t0, t1, umap in zip(received, ends, maps[1:]):
            committed = wps[wps[:, 2] <= t0][-COMMITTED:, :2]  # the last handed before the update
            windows.append(_window_scores(ticks, t0, t1, committed, umap, radius, turn))
    return {"code": code, "report": report, "changes": len(changes), "received": len(received), "windows": windows}


def _handed_waypoints(path: Path) -> np.ndarray:
    """(north, east, vehicle time handed over) of each waypoint in ``waypoints.csv``."""
    if not path.is_file():
        return np.zeros((0, 3))
    rows = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    rows = np.atleast_1d(rows)
    return np.stack([rows["north"], rows["east"], rows["t"]], axis=1).astype(float) if rows.size else np.zeros((0, 3))


def _seeds(text: str) -> list[int]:
    """``--offline``: "1-8" or "1,5,9" (whole numbers) -> the seeds."""
    try:
        if "-" in text:
            lo, hi = (int(v) for v in text.split("-", 1))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--offline: expected seeds like 1-8 or 1,5,9, got {text!r}") from None
    if not seeds or len(seeds) > 1000:
        raise InputError(f"--offline: 1 to 1000 seeds, got {text!r}")
    return seeds


def _fmt(v, spec: str) -> str:
    return "n/a" if v is None else format(v, spec)


def main(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        raise InputError(f"--speed must be positive, got {args.speed}")
    try:
        counts = [int(c) for c in args.counts.split(",")]
    except ValueError:
        raise InputError(f"--counts: expected whole numbers, got {args.counts!r}") from None
    if any(not 1 <= c <= 50 for c in counts):
        raise InputError(f"--counts: each in 1..50, got {args.counts!r}")
    kinds = [k.strip() for k in args.kinds.split(",")]
    bad = sorted(set(kinds) - {"move", "small", "estimator"})
    if bad:
        raise InputError(f"--kinds: unknown {bad[0]!r} (move, small, estimator)")
    if args.offline:
        from testkit.bench.update_windows import run

        kinds = [k for k in kinds if k != "estimator"]
        return run(args.scenario or SCENARIOS, kinds, counts, _seeds(args.offline), next_map, score_window)
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-updates-"))
    rng = np.random.default_rng(args.seed)
    plan = [(s, k, c) for s in (args.scenario or SCENARIOS) for k in kinds for c in (counts if k != "estimator" else [0])]
    print(f"updates: {len(plan)} flights at {args.speed:g}x lockstep, logs in {out}", file=sys.stderr)
    head = (f"{'scenario':<18}{'maps':>10}{'exit':>5}{'changes':>8}{'taken':>6}{'RMSE m':>8}{'max m':>7}"
            f"{'windows >= greedy, ergodic':>28}{'worst flown/best base':>23}")
    print(head)
    print("-" * len(head))
    all_ok = True
    n_windows = n_met = n_ties = 0
    worst = None
    for i, (scenario, kind, count) in track(list(enumerate(plan, 1)), "update flights"):
        label = "estimator" if kind == "estimator" else f"{kind} x{count}"
        print(f"  [{i}/{len(plan)}] {scenario} {label} ...", file=sys.stderr, flush=True)
        res = fly_with_updates(scenario, kind, count, out / f"{scenario}-{kind}-{count}", args.speed, rng)
        r = res["report"]
        rmse, mx = r.get("tracking_rmse_m"), r.get("max_tracking_error_m")
        wins = [w for w in res["windows"] if w is not None]
        beats = sum(w["flown"] >= max(w["greedy"], w["ergodic"]) for w in wins)
        ratio = min((w["flown"] / max(w["greedy"], w["ergodic"], 1e-12) for w in wins), default=None)
        once = kind == "estimator" or res["received"] == res["changes"]
        ok = (res["code"] == 0 and once and rmse is not None and rmse <= GOALS["rmse"]
              and mx is not None and mx <= GOALS["max"] and beats == len(wins))
        all_ok &= ok
        n_windows += len(wins)
        n_met += beats
        n_ties += sum(near_tie(w) for w in wins)
        worst = ratio if worst is None or (ratio is not None and ratio < worst) else worst
        changes = "-" if kind == "estimator" else str(res["changes"])
        print(f"{scenario:<18}{label:>10}{res['code']:>5}{changes:>8}{res['received']:>6}{_fmt(rmse, '.3f'):>8}"
              f"{_fmt(mx, '.3f'):>7}{f'{beats}/{len(wins)}':>28}{_fmt(ratio, '.2f'):>23}"
              + ("" if ok else "   <- misses a goal"), flush=True)
        for k, w in enumerate(res["windows"]):
            if w is not None:
                print(f"    window {k + 1}: {w['length_m']:.1f} m (prefix {w['prefix_m']:.1f} m)  gain flown "
                      f"{w['flown']:.4f}  greedy {w['greedy']:.4f}  ergodic {w['ergodic']:.4f}"
                      + ("" if w["flown"] >= max(w["greedy"], w["ergodic"]) else
                         "  <- below a baseline" + (" (near-tie)" if near_tie(w) else "")))
    print(f"windows: {n_met}/{n_windows} at least as good as both baselines, worst flown/best baseline "
          f"{_fmt(worst, '.2f')}; of the {n_windows - n_met} missed, {n_ties} near-ties (all three gain < 0.5 % "
          "of the map, or flown within 1 % of the best baseline; still missed)")
    print(f"goals: one update taken per change, RMSE <= {GOALS['rmse']} m and max <= {GOALS['max']} m through "
          "every update, after each update the flown path scores on the new map at least as well as greedy and "
          "ergodic over the same length (worst flown/best baseline >= 1)")
    return 0 if all_ok else 1


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
