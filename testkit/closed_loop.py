"""Closed-loop runs of the ``Follower`` on the ``LaggedPointMass`` (tests and benchmark only).

The thesis's two path-following shapes (§3.4.1–3.4.2) and a runner that flies them at a fixed
control rate, recording the tracking error against the virtual target (eq. 3.32).

Metrics (our definitions, printed by ``companion bench follower``): the run is measured from
the *first convergence* (the first tick with ``||e_p|| <= converged_m``, default 0.1 m) to the
tick the target reaches the end of the path; RMSE and max of ``||e_p||`` and the mean speed
``||v||`` of the vehicle over that window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from companion.config import FollowerConfig
from companion.follower.outer_loop import Follower
from testkit.point_mass import LaggedPointMass

__all__ = [
    "thesis_test1_waypoints",
    "thesis_test2_waypoints",
    "ClosedLoopRun",
    "fly",
]


def thesis_test1_waypoints(altitude_m: float = 1.0, laps: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Thesis Test 1 (§3.4.1): start ``(-4, -5)``, first waypoint ``(-3, -4)``, then a path that
    ends in a ~1 m circle: 5 waypoints on a 1.3 m circle (the cubic B-spline of a regular
    pentagon runs at about 0.77-0.8 of its radius), entered ``laps`` times.

    Returns ``(start_ned, waypoints_ned)``; the altitude is constant (NED ``z = -altitude``).
    """
    z = -altitude_m
    lead = [(-3.0, -4.0), (-2.0, -3.0), (-0.8, -2.4), (0.4, -1.8), (1.2, -0.9)]
    centre, radius = (2.0, 0.6), 1.3
    circle = []
    for k in range(5):
        a = -0.5 * math.pi - 0.6 + k * 2.0 * math.pi / 5.0  # counter-clockwise seen from above
        circle.append((centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)))
    pts = lead + circle * laps
    return np.array([-4.0, -5.0, z]), np.array([(n, e, z) for n, e in pts])


def thesis_test2_waypoints(
    count: int = 40, a: float = 2.0, b: float = 1.0, altitude_m: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Thesis Test 2 (§3.4.2): the first ``count`` waypoints of the CLV spiral (eq. 3.24–3.25)
    with ``a = 2, b = 1``, ``V_CLV = 1``, ``Dr = 2``, centred on the origin; the vehicle starts
    on the first waypoint. Returns ``(start_ned, waypoints_ned)``.
    """
    v_clv, dr = 1.0, 2.0
    pts = []
    for g in range(count):
        r = math.sqrt(dr * v_clv * g / math.pi)
        th = math.sqrt(4.0 * math.pi * v_clv * g / dr)
        pts.append((a * r * math.cos(th), b * r * math.sin(th), -altitude_m))
    wps = np.array(pts)
    return wps[0].copy(), wps


@dataclass
class ClosedLoopRun:
    """Per-tick records of one closed-loop flight, and its metrics."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    target: np.ndarray
    error: np.ndarray  # ||e_p|| per tick, m
    waiting: np.ndarray  # target at the end of the path
    hover_thrust: np.ndarray  # estimate in use
    tick_ns: np.ndarray  # time spent in Follower.tick (clock units, ns), zeros untimed
    converged_m: float = 0.1
    inner_loop: tuple | None = None  # Follower.inner_loop at the end of the run

    def window(self) -> slice:
        """From the first convergence to the target reaching the end of the path."""
        idx = np.flatnonzero(self.error <= self.converged_m)
        start = int(idx[0]) if idx.size else len(self.error)
        ends = np.flatnonzero(self.waiting)
        end = int(ends[0]) + 1 if ends.size else len(self.error)
        return slice(start, max(end, start))

    @property
    def converged(self) -> bool:
        w = self.window()
        return w.stop > w.start

    @property
    def rmse(self) -> float:
        e = self.error[self.window()]
        return float(np.sqrt(np.mean(e * e))) if e.size else math.inf

    @property
    def max_error(self) -> float:
        e = self.error[self.window()]
        return float(e.max()) if e.size else math.inf

    @property
    def mean_speed(self) -> float:
        v = self.velocity[self.window()]
        return float(np.linalg.norm(v, axis=1).mean()) if len(v) else 0.0

    @property
    def convergence_time(self) -> float:
        w = self.window()
        return float(self.t[w.start]) if w.stop > w.start else math.inf

    @property
    def median_tick_us(self) -> float:
        return float(np.median(self.tick_ns)) / 1000.0


def fly(
    start_ned,
    waypoints_ned,
    config: FollowerConfig | None = None,
    duration_s: float | None = None,
    rate_hz: float = 50.0,
    vehicle: LaggedPointMass | None = None,
    assumed_hover_thrust: float = 0.49,
    mass_kg: float = 1.0,
    extra_time_s: float = 0.5,
    converged_m: float = 0.1,
    use_measured_accel: bool = False,
    position_noise_m: float = 0.0,
    velocity_noise_mps: float = 0.0,
    seed: int = 0,
    clock: Callable[[], int] | None = None,
) -> ClosedLoopRun:
    """Fly ``waypoints_ned`` from ``start_ned`` with a ``Follower`` on a ``LaggedPointMass``.

    Runs until the target has waited ``extra_time_s`` at the end of the path, or for
    ``duration_s`` (default: a generous bound from the path length). With ``clock`` (e.g.
    ``time.perf_counter_ns``, passed by the benchmark; this package reads no clock itself)
    each ``Follower.tick`` is timed, in the clock's units. Optional white Gaussian noise on the measured position and
    velocity (seeded); the recorded error is against the true position.
    """
    rng = np.random.default_rng(seed)
    cfg = FollowerConfig() if config is None else config
    veh = vehicle or LaggedPointMass(position=start_ned, mass=mass_kg)
    fol = Follower(cfg, mass_kg=mass_kg, hover_thrust=assumed_hover_thrust)
    fol.extend(waypoints_ned)
    dt = 1.0 / rate_hz
    if duration_s is None:
        length = float(np.sum(np.linalg.norm(np.diff(waypoints_ned, axis=0), axis=1)))
        duration_s = 10.0 + 3.0 * length / max(cfg.v_des, 0.1)
    n = int(round(duration_s * rate_hz)) + 1
    rec = {k: np.zeros((n, 3)) for k in ("p", "v", "tgt")}
    err, wait, hov, tns, ts = (np.zeros(n) for _ in range(5))
    wait = np.zeros(n, dtype=bool)
    waited = 0.0
    k_last = n
    if clock is None:
        def clock() -> int:
            return 0
    for k in range(n):
        p, v = veh.position.tolist(), veh.velocity.tolist()
        acc = veh.acceleration.tolist() if use_measured_accel else None
        pm, vm = p, v
        if position_noise_m > 0.0 or velocity_noise_mps > 0.0:
            pm = (veh.position + rng.normal(0.0, position_noise_m, 3)).tolist()
            vm = (veh.velocity + rng.normal(0.0, velocity_noise_mps, 3)).tolist()
        t0 = clock()
        cmd = fol.tick(0.0 if k == 0 else dt, pm, vm, acc)
        tns[k] = clock() - t0
        veh.command(cmd.quaternion, cmd.thrust)
        ts[k] = k * dt
        rec["p"][k], rec["v"][k], rec["tgt"][k] = p, v, cmd.target_position
        tp = cmd.target_position
        err[k] = math.sqrt((p[0] - tp[0]) ** 2 + (p[1] - tp[1]) ** 2 + (p[2] - tp[2]) ** 2)
        wait[k], hov[k] = cmd.waiting_at_end, cmd.hover_thrust
        veh.step(dt)
        if cmd.waiting_at_end:
            waited += dt
            if waited >= extra_time_s:
                k_last = k + 1
                break
    s = slice(0, k_last)
    return ClosedLoopRun(
        ts[s], rec["p"][s], rec["v"][s], rec["tgt"][s], err[s], wait[s], hov[s], tns[s],
        converged_m, fol.inner_loop,
    )
