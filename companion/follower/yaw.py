"""Yaw planning for the sensor (issue 15): where the vehicle's nose points, within a yaw-rate
limit. Pure numerics: time enters as ``dt`` (s), angles are radians, NED yaw (0 = north,
positive towards east).

Modes: ``path`` (along the path tangent: a forward or body-fixed camera looks where it flies),
``hold`` (a fixed yaw: a gimbal, or a sensor that does not care), ``peak`` (towards the peak
being surveyed). The yaw moves towards its target by the shorter way round, at most
``max_rate_deg_s * dt`` per update, and is returned wrapped to (-pi, pi] (no jump across
+-pi: the step is taken on the unwrapped angle).

The autopilot's yaw loop lags (PX4: about ``1 / MC_YAW_P`` s, so a ramp of 30 deg/s trails by
about 11 deg): the setpoint sent leads the plan, ``psi_sp = psi + lead_s * dpsi/dt +
lead_accel_s2 * d2psi/dt2`` (rates as the plan's steps per tick), so a loop with that lag (first
order: ``lead_s``; its rate loop: ``lead_accel_s2``) follows the plan itself (``yaw`` is the
plan, ``update`` returns the setpoint; with no lead they are the same). The plan is recovered
from the setpoints sent by ``plan_from_setpoints``.
"""

from __future__ import annotations

import math

__all__ = ["YawPlanner", "wrap_angle", "YAW_MODES", "yaw_planner", "plan_from_setpoints", "PeakTarget", "highest_peak"]

YAW_MODES = ("path", "hold", "peak")


def wrap_angle(a: float) -> float:
    """``a`` wrapped to (-pi, pi]."""
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def _heading(v) -> float | None:
    """The NED heading of a (north, east) vector, None when it is too short or not finite."""
    if v is None:
        return None
    n, e = float(v[0]), float(v[1])
    if not (math.isfinite(n) and math.isfinite(e)) or math.hypot(n, e) < 1e-9:
        return None
    return math.atan2(e, n)


class YawPlanner:
    """The yaw setpoint (module docstring). ``hold_yaw_deg`` is the held yaw (``hold``);
    ``initial_yaw_rad`` the vehicle's yaw when planning starts; ``peak_min_distance_m`` the
    distance to the peak below which ``peak`` keeps its last target (right above it the
    bearing is meaningless); ``lead_s`` the setpoint's lead (module docstring);
    ``max_accel_deg_s2`` limits the plan's yaw acceleration too (a rate reversal is ramped,
    braking so as to stop on the target), infinite by default."""

    def __init__(self, mode: str = "path", max_rate_deg_s: float = 45.0, hold_yaw_deg: float = 0.0,
                 initial_yaw_rad: float = 0.0, peak_min_distance_m: float = 0.5, lead_s: float = 0.0,
                 max_accel_deg_s2: float = math.inf, lead_accel_s2: float = 0.0):
        if mode not in YAW_MODES:
            raise ValueError(f"yaw mode must be one of {', '.join(YAW_MODES)}, got {mode!r}")
        if not (math.isfinite(max_rate_deg_s) and max_rate_deg_s > 0):
            raise ValueError(f"yaw max_rate_deg_s must be > 0, got {max_rate_deg_s!r}")
        for name, v in (("hold_yaw_deg", hold_yaw_deg), ("initial_yaw_rad", initial_yaw_rad),
                        ("peak_min_distance_m", peak_min_distance_m)):
            if not math.isfinite(v):
                raise ValueError(f"yaw {name} must be finite, got {v!r}")
        for name, v in (("lead_s", lead_s), ("lead_accel_s2", lead_accel_s2)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"yaw {name} must be >= 0, got {v!r}")
        self.lead_s, self.lead_accel_s2 = float(lead_s), float(lead_accel_s2)
        if not max_accel_deg_s2 > 0:
            raise ValueError(f"yaw max_accel_deg_s2 must be > 0, got {max_accel_deg_s2!r}")
        self.max_accel = math.radians(max_accel_deg_s2)
        self.rate = 0.0  # the plan's yaw rate (rad/s)
        self.mode = mode
        self.max_rate = math.radians(max_rate_deg_s)
        self.hold_yaw = wrap_angle(math.radians(hold_yaw_deg))
        self.peak_min_distance = float(peak_min_distance_m)
        self.yaw = wrap_angle(float(initial_yaw_rad))
        self.target = self.yaw if mode != "hold" else self.hold_yaw

    def reset(self, yaw_rad: float) -> None:
        """Start again from the vehicle's yaw ``yaw_rad`` (e.g. after a handover)."""
        self.yaw = wrap_angle(float(yaw_rad))

    def _target(self, path_tangent_ne, position_ne, peak_ne) -> float:
        if self.mode == "hold":
            return self.hold_yaw
        if self.mode == "path":
            h = _heading(path_tangent_ne)
        else:
            h = None
            if peak_ne is not None and position_ne is not None:
                pn, pe = (peak_ne.ne if isinstance(peak_ne, PeakTarget) else peak_ne)[:2]
                d = (float(pn) - float(position_ne[0]), float(pe) - float(position_ne[1]))
                if math.hypot(*d) >= self.peak_min_distance:
                    h = _heading(d)
        return self.target if h is None else h

    def update(self, dt: float, path_tangent_ne=None, position_ne=None, peak_ne=None) -> float:
        """Advance the plan ``yaw`` by ``dt`` s towards the mode's target (at most
        ``max_rate * dt``); returns the yaw setpoint (rad): the plan led by ``lead_s`` (module
        docstring). A missing or degenerate input (zero tangent, no peak) keeps the last target."""
        if not (math.isfinite(dt) and dt >= 0):
            raise ValueError(f"yaw update needs dt >= 0, got {dt!r}")
        self.target = self._target(path_tangent_ne, position_ne, peak_ne)
        err = wrap_angle(self.target - self.yaw)
        if math.isfinite(self.max_accel) and dt > 0:
            # the fastest rate that can still stop at the target, changed by at most accel * dt
            want = math.copysign(min(math.sqrt(2.0 * self.max_accel * abs(err)), self.max_rate), err)
            rate = max(self.rate - self.max_accel * dt, min(self.rate + self.max_accel * dt, want))
            step = rate * dt
            land = err / dt  # the rate that lands on the target this tick, then rest
            if abs(land) <= self.max_accel * dt and abs(land - self.rate) <= self.max_accel * dt:
                step = err
        else:
            step = max(-self.max_rate * dt, min(self.max_rate * dt, err))
        prev_rate = self.rate
        if dt > 0:
            self.rate = step / dt
        self.yaw = wrap_angle(self.yaw + step)
        if (self.lead_s > 0 or self.lead_accel_s2 > 0) and dt > 0:
            return wrap_angle(self.yaw + self.lead_s * self.rate + self.lead_accel_s2 * (self.rate - prev_rate) / dt)
        return self.yaw


def plan_from_setpoints(setpoints, times, lead_s: float, lead_accel_s2: float = 0.0):
    """The planned yaw (rad, unwrapped) behind setpoints sent by ``YawPlanner.update`` at
    vehicle ``times`` (s) with the leads: with ``a = lead_s / dt``, ``b = lead_accel_s2 / dt^2``,
    ``psi_k = (sp_k + (a + b) psi_(k-1) + b dt r_(k-1)) / (1 + a + b)``, ``r`` the plan's rate
    (the inverse of the lead, stable; the first plan is the first setpoint, at rest)."""
    import numpy as np

    sp = np.unwrap(np.asarray(setpoints, dtype=float))
    t = np.asarray(times, dtype=float)
    if (lead_s <= 0 and lead_accel_s2 <= 0) or sp.size == 0:
        return sp
    out = np.empty_like(sp)
    out[0], rate = sp[0], 0.0
    dts = np.diff(t)
    for k in range(1, sp.size):
        dt = float(dts[k - 1])
        if dt <= 0:
            out[k] = out[k - 1]
            continue
        a, b = lead_s / dt, lead_accel_s2 / (dt * dt)
        out[k] = (sp[k] + (a + b) * out[k - 1] + b * dt * rate) / (1.0 + a + b)
        rate = (out[k] - out[k - 1]) / dt
    return out


def highest_peak(umap, samples: int = 101) -> tuple[float, float]:
    """The (north, east) of ``umap``'s highest value on a ``samples`` x ``samples`` grid over
    its bounds (the ``peak`` mode's target)."""
    import numpy as np

    b = umap.bounds
    n, e = np.meshgrid(np.linspace(b[0], b[1], samples), np.linspace(b[2], b[3], samples), indexing="ij")
    pts = np.stack([n.ravel(), e.ravel()], axis=-1)
    k = int(np.argmax(np.asarray(umap.value(pts), dtype=float)))
    return float(pts[k, 0]), float(pts[k, 1])


class PeakTarget:
    """The ``peak`` mode's target as a live (north, east) pair: ``YawPlanner.update`` reads
    ``[0]`` and ``[1]`` each tick; ``choose(umap)`` re-chooses it on a new map (the highest
    peak of that map), so the nose follows the maps the flight receives."""

    def __init__(self, umap):
        self.ne = highest_peak(umap)
        self.maps = 1

    def choose(self, umap) -> None:
        self.ne = highest_peak(umap)  # one assignment: a reader sees the old pair or the new
        self.maps += 1

    def __getitem__(self, i: int) -> float:
        return self.ne[i]

    def __len__(self) -> int:
        return 2

    def __repr__(self) -> str:
        return f"PeakTarget({self.ne[0]:.3f}, {self.ne[1]:.3f}; map {self.maps})"


def yaw_planner(config, q_wxyz) -> YawPlanner | None:
    """The ``YawPlanner`` of a ``CompanionConfig`` (``sensor.yaw_mode``, ``sensor.yaw_rate_deg_s``,
    the held yaw ``follower.yaw_deg``) starting from the vehicle's attitude ``q_wxyz``; None for
    ``fixed`` (the constant ``follower.yaw_deg``)."""
    s = config.sensor
    if s.yaw_mode == "fixed":
        return None
    w, x, y, z = (float(c) for c in q_wxyz)
    yaw0 = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return YawPlanner(s.yaw_mode, s.yaw_rate_deg_s, config.follower.yaw_deg, yaw0 if math.isfinite(yaw0) else 0.0,
                      lead_s=s.yaw_lead_s, lead_accel_s2=s.yaw_lead_accel_s2, max_accel_deg_s2=s.yaw_accel_deg_s2 if s.yaw_accel_deg_s2 > 0 else math.inf)
