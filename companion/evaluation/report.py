"""``report.json`` from a flight log folder: tracking, speed, surveillance score, health.

Tracking is measured over the survey, from the *first convergence* (the first survey tick
with ``||e_p|| <= 0.1 m``, as in ``companion bench follower``) to the end of the survey,
leaving out ticks where the virtual target waits at the end of the path. The surveillance
score (SPEC §1) is computed per map flown (a new map starts a new union, eq. 1.2) over the
flown trajectory and over the waypoint discs; ``surveillance_score`` holds the first map's
figures and ``surveillance_scores`` the list.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from companion.logs.flightlog import FlightRecord, read_flight_log
from companion.evaluation.metrics import surveillance_score, trajectory_score

__all__ = ["build_report", "write_report", "CONVERGED_M"]

CONVERGED_M = 0.1


def _percentiles(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {"p50": float(np.percentile(x, 50)), "p99": float(np.percentile(x, 99)), "max": float(x.max())}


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


def build_report(record: FlightRecord, sensor_radius_m: float | None = None) -> dict:
    """The report dictionary of one flight (keys documented in the README)."""
    t = record.ticks
    meta = record.meta or {}
    outcome = meta.get("outcome", {})
    radius = sensor_radius_m
    if radius is None:
        radius = meta.get("config", {}).get("planner", {}).get("sensor_radius_m", 1.0)
    mask = tracking_window(t)
    err = t["position_error"][mask]
    speed = np.linalg.norm(t["velocity"][mask][:, :2], axis=1) if mask.any() else np.zeros(0)
    target_speed = np.linalg.norm(t["target_velocity"][mask][:, :2], axis=1) if mask.any() else np.zeros(0)
    surveying = t["surveying"] > 0.5
    streaming = t["streaming"] > 0.5
    airborne = np.flatnonzero(t["airborne"] > 0.5)
    report = {
        "scenario": meta.get("scenario"),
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
        "failsafes": [e for e in record.events if e.get("kind") == "failsafe"],
        "control_tick_us": _percentiles(t["tick_us"][streaming]),
        "pose_to_setpoint_latency_us": _percentiles(t["latency_us"][streaming]),
        "ticks": int(len(t["t"])),
        "hover_thrust_final": float(t["hover_thrust"][-1]) if len(t["t"]) else None,
        "link": meta.get("link_stats"),
        "wall_time_s": meta.get("wall_time_s"),
        "real_time_factor": None,
    }
    if report["wall_time_s"] and len(t["t"]) > 1:
        # vehicle time that passed while the companion ran, over the wall time it took
        report["real_time_factor"] = float(t["t"][-1] - t["t"][0]) / report["wall_time_s"]
    scores = []
    if record.maps:
        times = [m[0] for m in record.maps] + [math.inf]
        xy_all = t["position"][:, :2]
        wps = np.array([(w[0], w[1]) for w in record.waypoints]) if record.waypoints else np.zeros((0, 2))
        wp_t = np.array([w[4] for w in record.waypoints]) if record.waypoints else np.zeros(0)
        for n, (t0, grid, _means) in enumerate(record.maps):
            sel = surveying & (t["t"] >= t0) & (t["t"] < times[n + 1])
            traj = xy_all[sel]
            wsel = wps[(wp_t >= t0) & (wp_t < times[n + 1])]
            scores.append(
                {
                    "from_t": t0,
                    "trajectory": trajectory_score(grid, traj, radius) if len(traj) > 1 else 0.0,
                    "waypoints": surveillance_score(grid, wsel, radius) if len(wsel) else 0.0,
                }
            )
    report["surveillance_score"] = (
        {"trajectory": scores[0]["trajectory"], "waypoints": scores[0]["waypoints"]} if scores else None
    )
    report["surveillance_scores"] = scores
    return report


def write_report(directory, plots: bool = True) -> dict:
    """Write ``report.json`` (and the figures, with ``plots``) into a flight log folder."""
    record = read_flight_log(directory)
    report = build_report(record)
    Path(directory, "report.json").write_text(json.dumps(report, indent=1))
    if plots:
        from companion.evaluation.flight_plots import plot_flight

        report["figures"] = [str(p) for p in plot_flight(record, Path(directory))]
        Path(directory, "report.json").write_text(json.dumps(report, indent=1))
    return report
