"""`companion bench follower`: tracking RMSE, speed and tick time of the follower (issue 3).

Flies the thesis's Test 1 and Test 2 shapes (§3.4.1–3.4.2) on the lagged point-mass model of
``companion.follower.testing_model`` (thrust direction lag 0.1 s, magnitude lag 0.05 s, 20 ms
command delay, 50 Hz control), with the plain thesis law (eq. 3.36, ``FollowerConfig.thesis_law``)
and with the default law (lag-compensated, speed-profile limits, hover estimator), at
``V_des = 0.7`` and ``2`` m/s. RMSE, max error and mean speed are measured from the first
convergence (``||e_p|| <= 0.1 m``) to the target reaching the end of the path; the tick time is
the median of ``time.perf_counter_ns`` around ``Follower.tick`` over every tick of the run.

Goals (issue 3): RMSE <= 0.05 m with mean speed >= 90 % of V_des at 0.7 m/s; RMSE <= 0.15 m with
mean speed >= 1.2 m/s at 2 m/s; median tick <= 100 us.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from companion.config import FollowerConfig
from companion.follower.closed_loop import fly, thesis_test1_waypoints, thesis_test2_waypoints
from companion.follower.testing_model import LaggedPointMass

SHAPES = {"test1": thesis_test1_waypoints, "test2": thesis_test2_waypoints}
LAWS = ("thesis", "ours")
TICK_GOAL_US = 100.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speeds", default="0.7,2.0", help="V_des values, m/s (default 0.7,2.0)")
    parser.add_argument("--shapes", default="test1,test2", help="test1,test2")
    parser.add_argument("--laws", default="thesis,ours", help="thesis,ours")
    parser.add_argument("--rate", type=float, default=50.0, help="control rate, Hz")
    parser.add_argument(
        "--hover-error", type=float, default=0.0,
        help="relative error of the assumed hover thrust, e.g. 0.3 (default 0)",
    )
    parser.add_argument("--repeat", type=int, default=1, help="runs per case (tick-time median)")
    g = parser.add_argument_group("the vehicle model (the follower keeps its configured model)")
    g.add_argument("--tau-direction", type=float, default=0.1, help="thrust-direction lag, s")
    g.add_argument("--tau-thrust", type=float, default=0.05, help="thrust-magnitude lag, s")
    g.add_argument("--delay", type=float, default=0.02, help="command delay, s")
    g.add_argument("--drag", type=float, default=0.0, help="linear drag, N/(m/s) (SIH: 1.0)")
    g.add_argument("--velocity-noise", type=float, default=0.0, help="velocity noise std, m/s")
    g.add_argument("--position-noise", type=float, default=0.0, help="position noise std, m")
    parser.add_argument(
        "--robustness", action="store_true",
        help="also fly a mismatched vehicle: drag 1.0, tau_dir 0.15 s, delay 40 ms, noise",
    )


def _goal(v_des: float):
    """(max RMSE, min mean speed) of issue 3 for this speed, or None."""
    if math.isclose(v_des, 0.7):
        return 0.05, 0.9 * v_des
    if math.isclose(v_des, 2.0):
        return 0.15, 1.2
    return None


def _config(law: str, v_des: float) -> FollowerConfig:
    if law == "thesis":
        return FollowerConfig.thesis_law(v_des=v_des)
    return FollowerConfig(v_des=v_des)


def _parse_list(text: str, allowed=None, kind=str):
    items = [kind(x) for x in text.split(",") if x.strip()]
    if allowed is not None:
        bad = [x for x in items if x not in allowed]
        if bad:
            raise SystemExit(f"companion bench follower: unknown {bad[0]!r} (known: {', '.join(allowed)})")
    return items


def _table(args, shapes, speeds, laws, vehicle_kw, noise_kw, assumed, title):
    print(title)
    header = (
        f"{'shape':6} {'V_des':>5} {'law':6} {'conv s':>6} {'RMSE m':>7} {'max m':>6} "
        f"{'speed':>6} {'tick us':>7}  goal"
    )
    print(header)
    print("-" * len(header))
    all_ticks = {law: [] for law in laws}
    failures = []
    for shape in shapes:
        start, wps = SHAPES[shape]()
        for v in speeds:
            for law in laws:
                ticks = []
                for rep in range(max(args.repeat, 1)):
                    veh = LaggedPointMass(position=start, **vehicle_kw)
                    run = fly(start, wps, _config(law, v), rate_hz=args.rate, vehicle=veh,
                              assumed_hover_thrust=assumed, seed=rep, **noise_kw)
                    ticks.append(run.tick_ns)
                ns = np.concatenate(ticks)
                all_ticks[law].append(ns)
                goal = _goal(v)
                verdict = ""
                if goal is not None:
                    ok = run.rmse <= goal[0] and run.mean_speed >= goal[1]
                    verdict = "met" if ok else "MISSED"
                    if law == "ours" and not ok:
                        failures.append(f"{shape} at {v:g} m/s")
                print(
                    f"{shape:6} {v:5.2f} {law:6} {run.convergence_time:6.2f} {run.rmse:7.4f} "
                    f"{run.max_error:6.3f} {run.mean_speed:6.3f} {np.median(ns) / 1000:7.1f}  "
                    f"{verdict}"
                )
    print()
    return all_ticks, failures


def main(args) -> int:
    speeds = _parse_list(args.speeds, kind=float)
    shapes = _parse_list(args.shapes, SHAPES)
    laws = _parse_list(args.laws, LAWS)
    assumed = 0.49 * (1.0 + args.hover_error)
    vehicle_kw = dict(
        tau_direction=args.tau_direction, tau_thrust=args.tau_thrust, delay=args.delay,
        drag=args.drag,
    )
    noise_kw = dict(velocity_noise_mps=args.velocity_noise, position_noise_m=args.position_noise)
    title = (
        f"follower on the lagged point mass: tau_dir {args.tau_direction:g} s, tau_thrust "
        f"{args.tau_thrust:g} s, delay {args.delay * 1000:g} ms, drag {args.drag:g} N/(m/s), "
        f"{args.rate:g} Hz; assumed hover thrust {assumed:.3f} (true 0.49)\n"
        "metrics from the first ||e_p|| <= 0.1 m to the end of the path; thesis = eq. 3.36 "
        "(FollowerConfig.thesis_law()), ours = FollowerConfig() defaults\n"
    )
    all_ticks, failures = _table(args, shapes, speeds, laws, vehicle_kw, noise_kw, assumed, title)
    for law in laws:
        if all_ticks[law]:
            ns = np.concatenate(all_ticks[law])
            print(
                f"tick ({law}): median {np.median(ns) / 1000:.1f} us, p90 "
                f"{np.percentile(ns, 90) / 1000:.1f} us over {ns.size} ticks "
                f"(goal <= {TICK_GOAL_US:g} us median)"
            )
    if "ours" in laws:
        ns = np.concatenate(all_ticks["ours"]) if all_ticks["ours"] else np.zeros(0)
        tick_ok = ns.size and np.median(ns) / 1000 <= TICK_GOAL_US
        print(
            "goals (ours): "
            + ("tracking met" if not failures else "tracking MISSED for " + ", ".join(failures))
            + ("; tick met" if tick_ok else "; tick MISSED")
        )
    if args.robustness:
        print()
        vk = dict(tau_direction=0.15, tau_thrust=0.08, delay=0.04, drag=1.0)
        nk = dict(velocity_noise_mps=0.01, position_noise_m=0.003)
        _table(
            args, shapes, speeds, laws, vk, nk, assumed,
            "robustness: vehicle tau_dir 0.15 s, tau_thrust 0.08 s, delay 40 ms, drag 1.0 "
            "N/(m/s), noise 3 mm / 0.01 m/s; the follower still assumes 0.1 s / 0.05 s / 20 ms "
            "and learns the drag in flight\n",
        )
    return 0
