"""`companion bench follower`: tracking RMSE, speed and tick time of the follower (issue 3).

Flies the thesis's Test 1 and Test 2 shapes (§3.4.1–3.4.2) on the lagged point-mass model of
``testkit.point_mass`` (thrust direction lag 0.1 s, magnitude lag 0.05 s, 20 ms
command delay, 50 Hz control), with the plain thesis law (eq. 3.36, ``FollowerConfig.thesis_law``)
and with the default law (lag-compensated, speed-profile limits, hover estimator), at
``V_des = 0.7`` and ``2`` m/s. RMSE, max error and mean speed are measured from the first
convergence (``||e_p|| <= 0.1 m``) to the target reaching the end of the path; the tick time is
the median of ``time.perf_counter_ns`` around ``Follower.tick`` over every tick of the run.

Goals (issue 3): RMSE <= 0.05 m with mean speed >= 90 % of V_des at 0.7 m/s; RMSE <= 0.15 m with
mean speed >= 1.2 m/s at 2 m/s; median tick <= 100 us. ``--identification`` adds the table of
issue 11 item 4: attitude lags 0.05/0.10/0.20 s x true hover thrust 0.10/0.49/0.75, the
inner-loop identification on and off (RMSE, max error, altitude excursion, values in use).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from companion.config import FollowerConfig
from companion.errors import InputError
from testkit.closed_loop import fly, thesis_test1_waypoints, thesis_test2_waypoints
from testkit.point_mass import LaggedPointMass
from companion.live.progress import track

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
        "--sitl-stub", action="store_true",
        help="also fly the sitl_stub's physics and PX4-like inner loop (in process, no MAVLink)",
    )
    parser.add_argument(
        "--identification", action="store_true",
        help="also fly lags 0.05/0.10/0.20 s x true hover thrust 0.10/0.49/0.75 (config 0.49), "
        "inner-loop identification on and off",
    )
    parser.add_argument(
        "--robustness", action="store_true",
        help="also fly a mismatched vehicle: drag 1.0, tau_dir 0.15 s, delay 40 ms, noise",
    )
    parser.add_argument(
        "--tick-cpu", type=int, default=0, metavar="N",
        help="only the tick's CPU (time.thread_time_ns): N ticks of Follower.tick and of "
        "Follower.tick_reference on a survey spiral, interleaved (e.g. 20000)",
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


def _parse_list(text: str, allowed=None, kind=str, what="value"):
    try:
        items = [kind(x.strip()) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(f"bench follower: bad {what} list {text!r}") from None
    if not items:
        raise InputError(f"bench follower: empty {what} list")
    if allowed is not None:
        bad = [x for x in items if x not in allowed]
        if bad:
            raise InputError(
                f"bench follower: unknown {what} {bad[0]!r} (known: {', '.join(allowed)})"
            )
    if kind is float and not all(math.isfinite(x) and x > 0 for x in items):
        raise InputError(f"bench follower: {what} must be finite and > 0, got {text!r}")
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
    for shape in track(shapes, "shapes"):
        start, wps = SHAPES[shape]()
        for v in speeds:
            for law in laws:
                ticks = []
                for rep in range(max(args.repeat, 1)):
                    veh = LaggedPointMass(position=start, **vehicle_kw)
                    run = fly(start, wps, _config(law, v), rate_hz=args.rate, vehicle=veh,
                              assumed_hover_thrust=assumed, seed=rep,
                              clock=time.perf_counter_ns, **noise_kw)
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


def _fly_stub(start, wps, cfg: FollowerConfig, rate_hz: float):
    """The follower on ``sitl_stub.sim.Simulation`` (MuJoCo quadx, PX4-like attitude and rate
    loops, SIH drag), stepped in process: take off to 1 m, switch to OFFBOARD, fly the path.
    Returns the ``ClosedLoopRun`` arrays the tables use (tick time is the follower's only)."""

    from companion.follower import Follower
    from testkit.closed_loop import ClosedLoopRun
    from sitl_stub.autopilot import AttitudeSetpoint, Mode
    from sitl_stub.config import load_sim_config
    from sitl_stub.sim import Simulation

    sim_cfg = load_sim_config(None)
    sim = Simulation(sim_cfg)
    sim.dyn.reset_pose((float(start[0]), float(start[1]), None))
    ap = sim.autopilot
    ap.takeoff_alt_param = -float(start[2])
    ap.takeoff(math.nan, sim.time_s, sim.dyn.state())
    ap.arm(True, False, sim.time_s, sim.dyn.state())
    dt = 1.0 / rate_hz
    steps = max(1, round(dt / sim.dt))
    dt = steps * sim.dt
    for _ in range(int(6.0 / dt)):  # climb and settle in TAKEOFF
        sim.run_steps(steps)
    fol = Follower(cfg, mass_kg=sim_cfg.vehicle.mass_kg, hover_thrust=0.49)
    fol.extend(wps)
    rows, ticks = [], []
    waited = 0
    for k in range(int(200.0 / dt)):
        tr = sim.truth()
        t0 = time.perf_counter_ns()
        cmd = fol.tick(0.0 if k == 0 else dt, tr["position_ned"], tr["velocity_ned"])
        ticks.append(time.perf_counter_ns() - t0)
        ap.offer_setpoint(AttitudeSetpoint(cmd.quaternion, None, cmd.thrust), sim.time_s)
        if k == 5:  # PX4 wants the stream first
            ap.set_mode(Mode.OFFBOARD, sim.time_s, sim.dyn.state())
        sim.run_steps(steps)
        if k > 5:
            rows.append((k * dt, *tr["position_ned"], *tr["velocity_ned"],
                         *cmd.target_position, cmd.position_error, cmd.waiting_at_end,
                         cmd.hover_thrust))
        if cmd.waiting_at_end:
            waited += 1
            if waited * dt >= 0.5:
                break
    a = np.array(rows, dtype=float)
    return ClosedLoopRun(a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], a[:, 10],
                         a[:, 11].astype(bool), a[:, 12], np.array(ticks[6:], dtype=float))


def _stub_table(args, shapes, speeds, laws) -> None:
    print(
        "sitl_stub vehicle (MuJoCo quadx, PX4-like inner loop, SIH drag), stepped in process; "
        "same metrics\n"
    )
    header = f"{'shape':6} {'V_des':>5} {'law':6} {'conv s':>6} {'RMSE m':>7} {'max m':>6} {'speed':>6}  goal"
    print(header)
    print("-" * len(header))
    for shape in shapes:
        start, wps = SHAPES[shape]()
        for v in speeds:
            for law in laws:
                run = _fly_stub(start, wps, _config(law, v), args.rate)
                goal = _goal(v)
                verdict = ""
                if goal is not None:
                    ok = run.rmse <= goal[0] and run.mean_speed >= goal[1]
                    verdict = "met" if ok else "MISSED"
                print(
                    f"{shape:6} {v:5.2f} {law:6} {run.convergence_time:6.2f} {run.rmse:7.4f} "
                    f"{run.max_error:6.3f} {run.mean_speed:6.3f}  {verdict}"
                )
    print()


IDENT_LAGS = (0.05, 0.10, 0.20)
IDENT_HOVERS = (0.10, 0.49, 0.75)


def _identification_table(args, shapes) -> None:
    """Issue 11 item 4: the follower (configured 0.1 s / 20 ms / hover 0.49) on vehicles with
    other attitude lags and hover thrusts, identification on and off."""
    print(
        "identification: vehicle attitude lag x true hover thrust; the follower is configured "
        "tau 0.1 s, delay 20 ms, hover 0.49 (V_des 0.7)\n"
        "RMSE / max from the first convergence; alt = max |altitude error| over the whole run; "
        "identified = (tau_att s, delay ms) in use at the end\n"
    )
    header = (
        f"{'shape':6} {'lag s':>5} {'hover':>5} {'ident':5} {'RMSE m':>7} {'max m':>6} "
        f"{'alt m':>6} {'identified':>12} {'tick us':>7}"
    )
    print(header)
    print("-" * len(header))
    for shape in shapes:
        start, wps = SHAPES[shape]()
        for lag in IDENT_LAGS:
            for hover in IDENT_HOVERS:
                for ident in (True, False):
                    veh = LaggedPointMass(position=start, tau_direction=lag, hover_thrust=hover)
                    cfg = FollowerConfig(v_des=0.7, identify=ident)
                    run = fly(start, wps, cfg, rate_hz=args.rate, vehicle=veh,
                              assumed_hover_thrust=0.49, clock=time.perf_counter_ns)
                    alt = float(np.abs(run.position[:, 2] - run.target[:, 2]).max())
                    il = run.inner_loop
                    used = f"{il[0]:.3f}/{il[2] * 1000:.0f}" if il is not None else "-"
                    print(
                        f"{shape:6} {lag:5.2f} {hover:5.2f} {'on' if ident else 'off':5} "
                        f"{run.rmse:7.4f} {run.max_error:6.3f} {alt:6.3f} {used:>12} "
                        f"{run.median_tick_us:7.1f}"
                    )
    print()


def _tick_cpu(ticks: int, rate_hz: float) -> None:
    """Issue 13: CPU per ``Follower.tick`` (``FastTick``) and ``Follower.tick_reference`` on the
    CLV survey spiral (Test 2's, 400 waypoints), default law, on the lagged point mass. The
    waypoints stream in as in a survey (appended while fewer than 3 segments are left, timed
    apart); the two followers fly in alternating blocks of 500 ticks so they share the load."""
    from companion.follower import Follower

    start, wps = thesis_test2_waypoints(count=400)
    dt = 1.0 / rate_hz
    clock = time.thread_time_ns
    runs = {}
    for name in ("tick", "tick_reference"):
        fol = Follower(FollowerConfig(), mass_kg=1.0, hover_thrust=0.49)
        fol.extend(wps[:4])
        runs[name] = [fol, getattr(fol, name), LaggedPointMass(position=start), np.zeros(ticks),
                      [], 4]
    for k0 in range(0, ticks, 500):
        for run in runs.values():
            fol, tick, veh, ns, appends, nxt = run
            for k in range(k0, min(k0 + 500, ticks)):
                p, v = veh.position.tolist(), veh.velocity.tolist()
                t0 = clock()
                cmd = tick(0.0 if k == 0 else dt, p, v)
                ns[k] = clock() - t0
                veh.command(cmd.quaternion, cmd.thrust)
                veh.step(dt)
                if fol.remaining_segments < 3.0 and nxt < len(wps):  # as the survey feed does
                    t0 = clock()
                    fol.append_waypoint(wps[nxt])
                    appends.append(clock() - t0)
                    nxt += 1
            run[5] = nxt
    print(f"follower tick CPU (time.thread_time_ns), {ticks} ticks of the survey spiral at "
          f"{rate_hz:g} Hz, FollowerConfig() defaults, waypoints streamed")
    for name, (fol, _, _, ns, appends, _) in runs.items():
        ap = np.array(appends, dtype=float)
        print(f"  {name:15} median {np.median(ns) / 1000:6.1f} us  p99 "
              f"{np.percentile(ns, 99) / 1000:6.1f} us  mean {ns.mean() / 1000:6.1f} us  "
              f"(gamma {fol.gamma:.1f} of {fol.gamma_max:g}); append_waypoint median "
              f"{np.median(ap) / 1000 if ap.size else 0.0:.1f} us over {ap.size}")


def main(args) -> int:
    if args.tick_cpu:
        if not 100 <= args.tick_cpu <= 10_000_000:
            raise InputError(f"bench follower: --tick-cpu must be in [100, 1e7], got {args.tick_cpu}")
        if not (math.isfinite(args.rate) and args.rate > 0):
            raise InputError(f"bench follower: --rate must be > 0, got {args.rate!r}")
        _tick_cpu(args.tick_cpu, args.rate)
        return 0
    speeds = _parse_list(args.speeds, kind=float, what="speed")
    shapes = _parse_list(args.shapes, SHAPES, what="shape")
    laws = _parse_list(args.laws, LAWS, what="law")
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise InputError(f"bench follower: --rate must be > 0, got {args.rate!r}")
    if not -0.5 <= args.hover_error <= 0.5:
        raise InputError("bench follower: --hover-error must be within [-0.5, 0.5]")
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
                f"{np.percentile(ns, 90) / 1000:.1f} us, p99 {np.percentile(ns, 99) / 1000:.1f} us "
                f"over {ns.size} ticks (goal <= {TICK_GOAL_US:g} us median)"
            )
    if "ours" in laws:
        ns = np.concatenate(all_ticks["ours"]) if all_ticks["ours"] else np.zeros(0)
        tick_ok = ns.size and np.median(ns) / 1000 <= TICK_GOAL_US
        print(
            "goals (ours): "
            + ("tracking met" if not failures else "tracking MISSED for " + ", ".join(failures))
            + ("; tick met" if tick_ok else "; tick MISSED")
        )
    if args.sitl_stub:
        print()
        _stub_table(args, shapes, speeds, laws)
    if args.identification:
        print()
        _identification_table(args, shapes)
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
