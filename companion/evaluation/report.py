"""``report.json`` from a flight log folder: verdict, tracking, setpoint gaps, score, health.

Tracking is measured over the survey, from the *first convergence* (the first survey tick
with ``||e_p|| <= 0.1 m``, as in ``companion bench follower``) to the end of the survey,
leaving out ticks where the virtual target waits at the end of the path. The surveillance
score (SPEC §1) is computed per map flown, over the survey ticks while that map was in force
(a new map starts a new union, eq. 1.2); the whole-flight figure is eq. 1.2's objective, the
sum of the per-map scores (the single map's score when one map was flown). ``verdict`` is a
pure function of the report: "pass" or "fail: <reason>".

Issue 15: with a sensor model in the flight's config (``sensor:`` other than the disc) each
map's score also has ``expected_detected``: the expected detected mass fraction with the model
from the poses flown (altitude, attitude from the vehicle, ground speed; looks added by the
model's ``sensor.looks``, ``CoverageRaster.stamp_poses``), beside the disc's ``trajectory`` figure for comparison,
and ``write_report`` draws ``footprints.png``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.evaluation.metrics import CoverageRaster, surveillance_score, trajectory_score
from companion.logs.record import FlightRecord, read_flight_log

__all__ = ["build_report", "write_report", "verdict", "setpoint_gaps", "tracking_window", "CONVERGED_M"]

CONVERGED_M = 0.1
GOAL_KEYS = {"tracking_rmse_m": "tracking RMSE", "max_tracking_error_m": "max tracking error"}


def _percentiles(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {"p50": float(np.percentile(x, 50)), "p99": float(np.percentile(x, 99)), "max": float(x.max())}


def _gap_stats(x: np.ndarray) -> dict | None:
    if x.size == 0:
        return None
    p50, p99, p999 = np.percentile(x, [50, 99, 99.9])
    return {"p50": float(p50), "p99": float(p99), "p99_9": float(p999), "max": float(x.max()), "count": int(x.size)}


def setpoint_gaps(ticks: dict) -> dict:
    """Time between consecutive setpoints (pairs of adjacent streaming ticks), in seconds.

    ``vehicle_s`` from the pose times, ``wall_s`` from ``sent_wall_s`` (None when the log has no
    wall stamps), ``pose_period_s`` the median pose period, and the vehicle-time p99.9 and max
    in pose periods (issue 13's goal: <= 1.5 and <= 3).
    """
    t = ticks["t"]
    on = ticks["streaming"] > 0.5
    pairs = on[:-1] & on[1:]
    vehicle = np.diff(t)[pairs]
    sent = ticks.get("sent_wall_s")
    wall = None
    if sent is not None:
        stamped = pairs & (sent[:-1] > 0) & (sent[1:] > 0)
        if stamped.any():
            wall = _gap_stats(np.diff(sent)[stamped])
    period = float(np.median(np.diff(t))) if len(t) > 1 else None
    out = {"vehicle_s": _gap_stats(vehicle), "wall_s": wall, "pose_period_s": period, "p99_9_periods": None,
           "max_periods": None}
    if out["vehicle_s"] and period:
        out["p99_9_periods"] = out["vehicle_s"]["p99_9"] / period
        out["max_periods"] = out["vehicle_s"]["max"] / period
    return out


def tracking_window(ticks: dict) -> np.ndarray:
    """Boolean mask of the ticks that count for tracking (see module docstring)."""
    surveying = ticks["surveying"] > 0.5
    err = ticks["position_error"]
    ok = np.flatnonzero(surveying & (err <= CONVERGED_M))
    mask = np.zeros(err.shape, dtype=bool)
    if ok.size:
        mask[ok[0] :] = True
    waiting = ticks["gamma"] >= ticks["gamma_max"] - 1e-9
    return mask & surveying & ~waiting


def verdict(report: dict) -> str:
    """"pass" only when landed, disarmed, no failsafe, no error, tracking within the goals.

    Goals are ``report["goals"]`` (``tracking_rmse_m``, ``max_tracking_error_m``: upper limits in
    metres), when present. Otherwise "fail: <first reason>".
    """
    if report.get("error"):
        return f"fail: error: {report['error']}"
    failsafes = report.get("failsafes") or []
    if failsafes:
        first = failsafes[0]
        what = first.get("message") or first.get("kind") or "failsafe"
        return f"fail: {len(failsafes)} failsafe{'s' if len(failsafes) > 1 else ''} ({what})"
    if not report.get("landed"):
        return "fail: not landed"
    if not report.get("disarmed"):
        return "fail: not disarmed"
    for key, limit in (report.get("goals") or {}).items():
        if key not in GOAL_KEYS or limit is None:
            continue
        value = report.get(key)
        if value is None:
            return f"fail: no {GOAL_KEYS[key]} measured (goal <= {limit:.3f} m)"
        if value > limit:
            return f"fail: {GOAL_KEYS[key]} {value:.3f} m above the goal {limit:.3f} m"
    return "pass"


def _goals(meta: dict) -> dict:
    """Tracking goals from the metadata (``goals``) or the config (``config.goals``), if any."""
    goals = meta.get("goals")
    if goals is None:
        cfg = meta.get("config")
        goals = cfg.get("goals") if isinstance(cfg, dict) else None
    if not isinstance(goals, dict):
        return {}
    return {k: float(v) for k, v in goals.items() if k in GOAL_KEYS and isinstance(v, (int, float))}


def flight_sensor(meta: dict):
    """The sensor model of the flight's config (``meta["config"]``), None for the disc or when
    the config is missing or unreadable (the disc score stands alone)."""
    cfg = meta.get("config")
    if not isinstance(cfg, dict) or not isinstance(cfg.get("sensor"), dict) or cfg["sensor"].get("model", "disc") == "disc":
        return None
    from companion.config import CompanionConfig, from_dict
    from companion.sensor.build import build_sensor

    try:
        full = from_dict(CompanionConfig, cfg)
        return build_sensor(full.sensor, full.planner.sensor_radius_m, full.mission.altitude_m)
    except (ValueError, TypeError):
        return None


def survey_poses(record: FlightRecord, mask=None) -> np.ndarray:
    """The survey ticks' poses as rows ``n, e, d, qw, qx, qy, qz, ground speed`` (N, 8)."""
    t = record.ticks
    sel = (t["surveying"] > 0.5) if mask is None else mask
    v = np.hypot(t["velocity"][sel][:, 0], t["velocity"][sel][:, 1])
    return np.column_stack([t["position"][sel], t["q"][sel], v])


def _expected_detected(grid, poses: np.ndarray, sensor) -> float:
    from companion.sensor import rpy_from_quaternion

    poses = poses[(poses[:, 2] < 0) & np.all(np.isfinite(poses), axis=1)]
    if len(poses) == 0:
        return 0.0
    raster = CoverageRaster(grid, sensor)
    raster.stamp_poses(poses[:, :2], -poses[:, 2], rpy_from_quaternion(poses[:, 3:7]), poses[:, 7])
    return raster.covered_fraction()


def yaw_tracking(ticks: dict, lead_s: float = 0.0, lead_accel_s2: float = 0.0) -> dict | None:
    """Issue 15: the vehicle's yaw against the planned yaw (after the yaw-rate limit; recovered
    from the setpoints sent with the lead ``lead_s``, ``follower.yaw.plan_from_setpoints``) over
    the survey ticks answered with a setpoint: ``{"rms_deg", "p95_deg", "max_deg",
    "setpoint_span_deg", "vs_setpoint_rms_deg"}`` (the span: how far the plan turned)."""
    on = ticks["streaming"] > 0.5
    if on.sum() < 2:
        return None
    from companion.follower.yaw import plan_from_setpoints
    from companion.sensor import rpy_from_quaternion

    sp = ticks["rpy"][on][:, 2]
    plan = plan_from_setpoints(sp, ticks["t"][on], lead_s, lead_accel_s2)
    q = ticks["q"][on]
    ok = np.all(np.isfinite(q), axis=1) & (np.linalg.norm(np.nan_to_num(q), axis=1) > 0.5)  # a measured attitude
    sel = (ticks["surveying"][on] > 0.5) & ok
    if sel.sum() < 2:
        return None
    yaw = rpy_from_quaternion(np.where(ok[:, None], q, [1.0, 0.0, 0.0, 0.0]))[:, 2]
    err = np.degrees(np.abs(np.angle(np.exp(1j * (yaw - plan)))))[sel]
    raw = np.degrees(np.abs(np.angle(np.exp(1j * (yaw - sp)))))[sel]
    return {"rms_deg": float(np.sqrt(np.mean(err**2))), "p95_deg": float(np.percentile(err, 95)),
            "max_deg": float(err.max()), "setpoint_span_deg": float(np.degrees(np.ptp(plan[sel]))),
            "vs_setpoint_rms_deg": float(np.sqrt(np.mean(raw**2)))}


def survey_altitude(ticks: dict) -> dict | None:
    """Issue 15: the altitude flown over the survey ticks (m above home: ``-down``), its
    ``min_m`` / ``median_m`` / ``max_m``, and the follower's target altitude's
    (``target_min_m`` / ``target_max_m``; they differ with ``sensor.altitude_per_peak``), and
    the altitude error from that target (``error_rms_m``, ``error_max_m``); None without two
    measured survey ticks."""
    sel = ticks["surveying"] > 0.5
    z, zt = -ticks["position"][sel][:, 2], -ticks["target_position"][sel][:, 2]
    ok = np.isfinite(z) & np.isfinite(zt)
    if ok.sum() < 2:
        return None
    z, zt = z[ok], zt[ok]
    e = np.abs(z - zt)
    return {"min_m": float(z.min()), "median_m": float(np.median(z)), "max_m": float(z.max()),
            "target_min_m": float(zt.min()), "target_max_m": float(zt.max()),
            "error_rms_m": float(np.sqrt(np.mean(e**2))), "error_max_m": float(e.max())}


def _scores(record: FlightRecord, radius: float, sensor=None) -> dict | None:
    """Per-map scores over the time each map was in force, and the whole-flight figure (eq. 1.2)."""
    if not record.maps:
        return None
    t = record.ticks
    surveying = t["surveying"] > 0.5
    ends = [m[0] for m in record.maps[1:]] + [math.inf]
    xy_all = t["position"][:, :2]
    wps = np.array([(w[0], w[1]) for w in record.waypoints]) if record.waypoints else np.zeros((0, 2))
    wp_t = np.array([w[4] for w in record.waypoints]) if record.waypoints else np.zeros(0)
    per_map = []
    for (t0, grid, _means), t1 in zip(record.maps, ends):
        traj = xy_all[surveying & (t["t"] >= t0) & (t["t"] < t1)]
        wsel = wps[(wp_t >= t0) & (wp_t < t1)]
        per_map.append(
            {
                "from_t": t0,
                "to_t": None if math.isinf(t1) else t1,
                "trajectory": trajectory_score(grid, traj, radius) if len(traj) > 1 else 0.0,
                "waypoints": surveillance_score(grid, wsel, radius) if len(wsel) else 0.0,
            }
        )
        if sensor is not None:
            sel = surveying & (t["t"] >= t0) & (t["t"] < t1)
            per_map[-1]["expected_detected"] = _expected_detected(grid, survey_poses(record, sel), sensor)
    out = {
        "trajectory": float(sum(s["trajectory"] for s in per_map)),
        "waypoints": float(sum(s["waypoints"] for s in per_map)),
        "per_map": per_map,
    }
    if sensor is not None:
        out["expected_detected"] = float(sum(s["expected_detected"] for s in per_map))
        out["sensor"] = repr(sensor)
    return out


def _log_errors(record: FlightRecord) -> list[str]:
    out = [str(e) for e in (record.meta or {}).get("log_errors") or []]
    for e in record.events:
        if e.get("kind") == "log_error" and e.get("message") not in out:
            out.append(str(e.get("message")))
    return out


def build_report(record: FlightRecord, sensor_radius_m: float | None = None) -> dict:
    """The report dictionary of one flight (keys documented in the README)."""
    t = record.ticks
    meta = record.meta or {}
    outcome = meta.get("outcome") or {}
    radius = sensor_radius_m
    if radius is None:
        radius = ((meta.get("config") or {}).get("planner") or {}).get("sensor_radius_m", 1.0)
    mask = tracking_window(t)
    err = t["position_error"][mask]
    speed = np.linalg.norm(t["velocity"][mask][:, :2], axis=1) if mask.any() else np.zeros(0)
    target_speed = np.linalg.norm(t["target_velocity"][mask][:, :2], axis=1) if mask.any() else np.zeros(0)
    streaming = t["streaming"] > 0.5
    airborne = np.flatnonzero(t["airborne"] > 0.5)
    on = np.flatnonzero(streaming)
    failsafes = [e for e in record.events if e.get("kind") == "failsafe"] or list(outcome.get("failsafes") or [])
    report = {
        "scenario": meta.get("scenario"),
        "verdict": None,
        "end_reason": outcome.get("reason"),
        "error": outcome.get("error"),
        "tracking_rmse_m": float(np.sqrt(np.mean(err**2))) if err.size else None,
        "max_tracking_error_m": float(err.max()) if err.size else None,
        "mean_speed_mps": float(speed.mean()) if speed.size else None,
        "mean_desired_speed_mps": float(target_speed.mean()) if target_speed.size else None,
        "tracked_time_s": float(mask.sum() * np.median(np.diff(t["t"]))) if mask.sum() > 1 else 0.0,
        "flight_time_s": float(t["t"][airborne[-1]] - t["t"][airborne[0]]) if airborne.size > 1 else 0.0,
        "survey_time_s": outcome.get("survey_time_s"),
        "waypoints": len(record.waypoints),
        "landed": bool(outcome.get("landed", False)),
        "disarmed": bool(outcome.get("disarmed", False)),
        "failsafes": failsafes,
        "goals": _goals(meta),
        "control_tick_us": _percentiles(t["tick_us"][streaming]),
        "pose_to_setpoint_latency_us": _percentiles(t["latency_us"][streaming]),
        "setpoint_gap": setpoint_gaps(t),
        "ticks": int(len(t["t"])),
        "hover_thrust_final": float(t["hover_thrust"][on[-1]]) if on.size else None,
        "hover_thrust_initial": meta.get("hover_thrust_initial"),
        "hover_source": meta.get("hover_source"),
        "map_placement": outcome.get("map_placement"),
        "vehicle_limits": outcome.get("vehicle_limits"),
        "log_errors": _log_errors(record),
        "link": meta.get("link_stats"),
        "wall_time_s": meta.get("wall_time_s"),
        "real_time_factor": None,
    }
    if report["wall_time_s"] and len(t["t"]) > 1:
        # vehicle time that passed while the companion ran, over the wall time it took
        report["real_time_factor"] = float(t["t"][-1] - t["t"][0]) / report["wall_time_s"]
    sc = (meta.get("config") or {}).get("sensor") or {}
    leads = [sc.get(k) if isinstance(sc.get(k), (int, float)) else 0.0 for k in ("yaw_lead_s", "yaw_lead_accel_s2")]
    report["yaw_tracking"] = yaw_tracking(t, *(float(v) for v in leads))
    report["survey_altitude"] = survey_altitude(t)
    score = _scores(record, radius, flight_sensor(meta))
    report["surveillance_score"] = score
    report["surveillance_scores"] = score["per_map"] if score else []
    report["verdict"] = verdict(report)
    return report


def _write_json(path: Path, report: dict) -> None:
    try:
        path.write_text(json.dumps(report, indent=1))
    except OSError as exc:
        raise InputError(f"{path}: cannot write the report ({exc.strerror or exc})") from None


def write_report(directory, plots: bool = True, record: FlightRecord | None = None) -> dict:
    """Write ``report.json`` (and the figures, with ``plots``) into a flight log folder."""
    if record is None:
        record = read_flight_log(directory)
    report = build_report(record)
    path = Path(directory, "report.json")
    _write_json(path, report)
    if plots:
        from companion.evaluation.flight_plots import plot_flight

        try:
            report["figures"] = [str(p) for p in plot_flight(record, Path(directory))]
            sensor = flight_sensor(record.meta or {})
            poses = survey_poses(record)
            if sensor is not None and record.maps and len(poses):
                from companion.evaluation.footprints_plot import plot_footprints

                out = plot_footprints(record.maps[0][1], poses, sensor, Path(directory, "footprints.png"))
                report["figures"].append(str(out))
        except OSError as exc:
            raise InputError(f"{directory}: cannot write the figures ({exc.strerror or exc})") from None
        _write_json(path, report)
    return report
