"""The fleet's report (issue 18): one folder with a ``vehicle-<k>/`` flight log per member.

``write_fleet_report(folder)`` reads every member's log (``report.json``, recomputed with
``recompute``; ``fleet.json`` from its ``FleetRunner``; the ticks) and writes ``fleet.json``
(per member: verdict, score, flight time, tracking, failsafes, fleet traffic and events; the
fleet: the surveillance score of the union of the members' survey paths on the first member's
map, the smallest measured separations between any two members while both were airborne, on
the shared wall clock of their setpoints (all airborne time, and while both surveyed), and how
often both minima were broken at once; and per phase of flight — take-off, transit, survey,
after the survey, landing — from every member's ``flight.tlog``: ``phase_tracks``) and
``fleet.png`` (top view: the map and every member's path). Each member's positions (and the
map) are moved from its own frame into the fleet's shared frame by its ``fleet.home_ned``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.evaluation.metrics import CoverageRaster
from companion.evaluation.report import write_report
from companion.fleet.frames import to_member_frame
from companion.fleet.phase_tracks import member_track, on_common_clock, phase_separations
from companion.logs.record import read_flight_log

__all__ = ["is_fleet_folder", "write_fleet_report"]


def member_dirs(folder: str | Path) -> list[tuple[int, Path]]:
    out = []
    for d in Path(folder).glob("vehicle-*"):
        tail = d.name.split("-", 1)[1]
        if d.is_dir() and tail.isdigit():
            out.append((int(tail), d))
    return sorted(out)


def is_fleet_folder(folder: str | Path) -> bool:
    """A folder of members' logs (``vehicle-<k>/``) and no flight log of its own."""
    f = Path(folder)
    return f.is_dir() and not (f / "ticks.npz").exists() and not (f / "flight.mcap").exists() and bool(member_dirs(f))


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object")
    return data


def _separations(tracks, min_h: float, min_v: float) -> dict:
    """Smallest horizontal and 3-D distances between members on a common wall-time grid."""
    best_h = best_3d = math.inf
    v_at = None
    losses = 0
    keys = sorted(tracks)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            (ta, pa), (tb, pb) = tracks[a], tracks[b]
            common = on_common_clock(ta, pa, tb, pb)
            if common is None:
                continue
            _, qa, qb = common
            dh = np.hypot(qa[:, 0] - qb[:, 0], qa[:, 1] - qb[:, 1])
            dv = np.abs(qa[:, 2] - qb[:, 2])
            k = int(np.argmin(dh))
            if dh[k] < best_h:
                best_h, v_at = float(dh[k]), float(dv[k])
            best_3d = min(best_3d, float(np.min(np.hypot(dh, dv))))
            losses += int(np.sum((dh < min_h) & (dv < min_v)))
    fin = lambda x: None if not math.isfinite(x) else x  # noqa: E731
    return {"min_horizontal_m": fin(best_h), "vertical_at_min_horizontal_m": v_at, "min_3d_m": fin(best_3d),
            "separation_lost_samples": losses}


def write_fleet_report(folder: str | Path, *, recompute: bool = True, plots: bool = True) -> dict:
    """Write ``fleet.json`` and ``fleet.png`` (module docstring); returns the fleet report."""
    folder = Path(folder)
    members = member_dirs(folder)
    if not members:
        raise InputError(f"{folder}: not a fleet folder (no vehicle-<k>/ flight logs)")
    per, tracks, survey_tracks, paths, phased = {}, {}, {}, {}, {}
    umap, radius, min_h, min_v = None, 1.0, 2.0, 1.0
    for k, d in members:
        rec = read_flight_log(d)
        rep = write_report(d, plots=plots, record=rec) if recompute or not (d / "report.json").is_file() \
            else _read_json(d / "report.json")
        fl = _read_json(d / "fleet.json") if (d / "fleet.json").is_file() else {}
        cfg = rec.meta.get("config") if isinstance(rec.meta.get("config"), dict) else {}
        radius = float(cfg.get("planner", {}).get("sensor_radius_m", radius))
        min_h = float(cfg.get("fleet", {}).get("min_separation_m", min_h))
        min_v = float(cfg.get("fleet", {}).get("vertical_separation_m", min_v))
        home = np.zeros(3)
        home[:] = np.asarray(cfg.get("fleet", {}).get("home_ned", (0.0, 0.0, 0.0)), dtype=float).reshape(-1)[:3]
        if umap is None and rec.maps:
            umap = to_member_frame(rec.maps[0][1], -home)  # back into the shared frame
        t = rec.ticks
        position = np.asarray(t["position"], dtype=float) + home  # the member's frame -> the shared one
        fly = (t["airborne"] > 0.5) & (t["sent_wall_s"] > 0)
        if np.count_nonzero(fly) >= 2:
            tracks[k] = (t["sent_wall_s"][fly], position[fly])
        surv = t["surveying"] > 0.5
        if np.count_nonzero(surv & fly) >= 2:
            survey_tracks[k] = (t["sent_wall_s"][surv & fly], position[surv & fly])
        paths[k] = position[surv][:, :2]
        track = member_track(d, rec.events, home)
        if track is not None:
            phased[k] = track
        score = rep.get("surveillance_score") or {}
        per[k] = {"verdict": rep.get("verdict"), "score": score.get("trajectory"),
                  "flight_time_s": rep.get("flight_time_s"), "tracking_rmse_m": rep.get("tracking_rmse_m"),
                  "failsafes": rep.get("failsafes"), "end_reason": rep.get("end_reason"),
                  "fleet_bytes_per_s": fl.get("bytes_per_s"), "segments_merged": fl.get("segments_merged"),
                  "events": fl.get("events")}
    fleet = {"members": len(members)}
    if umap is not None:
        raster = CoverageRaster(umap, radius)
        for p in paths.values():
            if len(p) >= 2:
                raster.stamp_path(p)
        fleet["score"] = raster.covered_fraction()
    fleet["airborne"] = _separations(tracks, min_h, min_v)
    fleet["surveying"] = _separations(survey_tracks, min_h, min_v)
    fleet["phases"] = phase_separations(phased)
    fleet["min_separation_m"], fleet["vertical_separation_m"] = min_h, min_v
    fleet["all_pass"] = all(m["verdict"] == "pass" for m in per.values())
    out = {"fleet": fleet, "vehicles": {str(k): v for k, v in per.items()}}
    (folder / "fleet.json").write_text(json.dumps(out, indent=1, default=float))
    if plots:
        _plot(folder / "fleet.png", umap, paths)
    return out


def _plot(path: Path, umap, paths) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    if umap is not None:
        b = umap.bounds
        n, e = np.meshgrid(np.linspace(b[0], b[1], 150), np.linspace(b[2], b[3], 150), indexing="ij")
        ax.contourf(e, n, np.asarray(umap.value(np.stack([n, e], -1))), 20, cmap="Greys")
    for k, p in sorted(paths.items()):
        if len(p):
            ax.plot(p[:, 1], p[:, 0], lw=1.2, label=f"vehicle {k}")
            ax.plot(p[0, 1], p[0, 0], "o", color=ax.lines[-1].get_color())
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("fleet: survey paths (top view)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
