"""`companion bench updates`: map updates in flight (issue 12), measured through the stub.

The thesis's scenarios 3 and 4 flown by ``companion run --map FILE`` against ``sitl-stub
--lockstep`` (capped at ``--speed``, so the vehicle clock runs at that many times the wall's and
the schedule below is kept), while this bench replaces FILE atomically (``companion.maps.publish``)
1, 3 and 10 times during the survey, evenly spread: with maps that move their mass elsewhere
(a new random mixture over the same bounds) and with maps of small changes (means moved by
~0.3 m, weights by +-10 %); and once with the simulated estimator publishing every 5 s
(``--estimator``). Per flight: the updates the companion took in against the changes made
(goal: exactly one per change), the tracking RMSE and max error over the survey (goals 0.05 m,
0.25 m), and after each update the flown path until the next one scored on the new map against
greedy and the ergodic baseline flown from the same point over the same length (goal: at least
as well as both).
"""

from __future__ import annotations

import argparse
import json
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
from testkit.launch import CompanionProcess, StubProcess
from companion.live.progress import track

SCENARIOS = ("test3_six_near_a", "test4_random15")
COUNTS = (1, 3, 10)
KINDS = ("move", "small")
GOALS = {"rmse": 0.05, "max": 0.25}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these (repeatable)")
    parser.add_argument("--counts", default="1,3,10", help="updates per flight (default 1,3,10)")
    parser.add_argument("--kinds", default="move,small,estimator", help="move, small, estimator")
    parser.add_argument("--speed", type=float, default=8.0, help="stub speed cap, x real time (default 8)")
    parser.add_argument("--seed", type=int, default=12, help="seed of the replacement maps")
    parser.add_argument("--out", metavar="DIR", help="keep the flight logs here (default: a temporary folder)")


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


def _window_scores(ticks: dict, t0: float, t1: float, umap, radius: float) -> dict | None:
    """The flown path in [t0, t1) on ``umap`` against greedy and ergodic of the same length."""
    sel = (ticks["t"] >= t0) & (ticks["t"] < t1) & (ticks["surveying"] > 0.5)
    path = ticks["position"][sel][:, :2]
    if len(path) < 10:
        return None
    length = polyline_length(path)
    if length < 1.0:
        return None

    def score(p):
        r = CoverageRaster(umap, radius)
        r.stamp_path(p)
        return r.covered_fraction()

    start = path[0]
    return {"length_m": length, "flown": score(path), "greedy": score(greedy(umap, start, radius, length)),
            "ergodic": score(ergodic(umap, start, radius, length))}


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
        for t0, t1, umap in zip(received, ends, maps[1:]):
            windows.append(_window_scores(ticks, t0, t1, umap, radius))
    return {"code": code, "report": report, "changes": len(changes), "received": len(received), "windows": windows}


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
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="bench-updates-"))
    rng = np.random.default_rng(args.seed)
    plan = [(s, k, c) for s in (args.scenario or SCENARIOS) for k in kinds for c in (counts if k != "estimator" else [0])]
    print(f"updates: {len(plan)} flights at {args.speed:g}x lockstep, logs in {out}", file=sys.stderr)
    head = (f"{'scenario':<18}{'maps':>10}{'exit':>5}{'changes':>8}{'taken':>6}{'RMSE m':>8}{'max m':>7}"
            f"{'windows >= greedy, ergodic':>28}{'worst flown/best base':>23}")
    print(head)
    print("-" * len(head))
    all_ok = True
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
        changes = "-" if kind == "estimator" else str(res["changes"])
        print(f"{scenario:<18}{label:>10}{res['code']:>5}{changes:>8}{res['received']:>6}{_fmt(rmse, '.3f'):>8}"
              f"{_fmt(mx, '.3f'):>7}{f'{beats}/{len(wins)}':>28}{_fmt(ratio, '.2f'):>23}"
              + ("" if ok else "   <- misses a goal"), flush=True)
    print(f"goals: one update taken per change, RMSE <= {GOALS['rmse']} m and max <= {GOALS['max']} m through "
          "every update, after each update the flown path scores on the new map at least as well as greedy and "
          "ergodic over the same length (worst flown/best baseline >= 1)")
    return 0 if all_ok else 1


if __name__ == "__main__":  # pragma: no cover
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
