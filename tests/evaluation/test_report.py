"""report.json: verdict, setpoint gaps, hover thrust and source, per-map scores, log errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from companion.evaluation.report import build_report, verdict, write_report
from companion.logs.flightlog import FlightLog
from companion.logs.record import read_flight_log
from companion.maps import GridMap

OK = {"landed": True, "disarmed": True, "failsafes": [], "error": None}


def test_verdict_pass_and_each_failure():
    assert verdict(OK) == "pass"
    assert verdict({**OK, "error": "link lost"}) == "fail: error: link lost"
    assert verdict({**OK, "failsafes": [{"kind": "failsafe", "message": "autopilot left OFFBOARD"}]}) == (
        "fail: 1 failsafe (autopilot left OFFBOARD)"
    )
    assert verdict({**OK, "landed": False}) == "fail: not landed"
    assert verdict({**OK, "disarmed": False}) == "fail: not disarmed"
    goals = {"tracking_rmse_m": 0.05, "max_tracking_error_m": 0.25}
    assert verdict({**OK, "goals": goals, "tracking_rmse_m": 0.04, "max_tracking_error_m": 0.2}) == "pass"
    assert verdict({**OK, "goals": goals, "tracking_rmse_m": 0.08, "max_tracking_error_m": 0.2}) == (
        "fail: tracking RMSE 0.080 m above the goal 0.050 m"
    )
    assert verdict({**OK, "goals": goals, "tracking_rmse_m": 0.04, "max_tracking_error_m": 0.3}).startswith(
        "fail: max tracking error 0.300 m"
    )
    assert verdict({**OK, "goals": goals, "tracking_rmse_m": None}).startswith("fail: no tracking RMSE measured")


def _flight(d, meta=None, gap_at=None):
    """60 streaming ticks at 50 Hz (hover estimate 0.30 -> 0.359), then 10 on the ground."""
    log = FlightLog(d, chunk_ticks=16)
    t = 0.0
    for k in range(60):
        t += 0.1 if k == gap_at else 0.02
        log.tick(t=t, position=(0.0, 0.0, -1.0), streaming=1.0, airborne=1.0, hover_thrust=0.30 + 0.001 * k,
                 sent_wall_s=1000.0 + 2 * t, position_error=0.05, surveying=1.0, gamma=k, gamma_max=100.0)
    for k in range(10):
        t += 0.02
        log.tick(t=t, position=(0.0, 0.0, 0.0))  # landed: not streaming, hover_thrust column 0
    log.save({"outcome": {**OK, "reason": "duration reached"}, **(meta or {})})
    return read_flight_log(d)


def test_hover_thrust_final_is_the_last_streaming_estimate_and_source_echoed(tmp_path):
    r = build_report(_flight(tmp_path, {"hover_source": "MPC_THR_HOVER", "hover_thrust_initial": 0.3}))
    assert r["hover_thrust_final"] == pytest.approx(0.359)
    assert r["hover_source"] == "MPC_THR_HOVER" and r["hover_thrust_initial"] == 0.3
    assert r["verdict"] == "pass"


def test_setpoint_gap_in_vehicle_and_wall_time(tmp_path):
    r = build_report(_flight(tmp_path, gap_at=30))
    g = r["setpoint_gap"]
    v, w = g["vehicle_s"], g["wall_s"]
    assert v["count"] == 59  # pairs of adjacent streaming ticks; the ground ticks are left out
    assert v["p50"] == pytest.approx(0.02) and v["max"] == pytest.approx(0.1)
    assert w["p50"] == pytest.approx(0.04) and w["max"] == pytest.approx(0.2)  # wall runs 2x here
    assert g["pose_period_s"] == pytest.approx(0.02)
    assert g["max_periods"] == pytest.approx(5.0)
    assert v["p99"] <= v["p99_9"] <= v["max"]


def test_setpoint_gap_without_wall_stamps(tmp_path):
    log = FlightLog(tmp_path)
    for k in range(5):
        log.tick(t=0.02 * k, streaming=1.0)
    log.save({})
    g = build_report(read_flight_log(tmp_path))["setpoint_gap"]
    assert g["wall_s"] is None and g["vehicle_s"]["count"] == 4


def test_goals_from_meta_drive_the_verdict(tmp_path):
    r = build_report(_flight(tmp_path, {"goals": {"tracking_rmse_m": 0.01}}))
    assert r["tracking_rmse_m"] == pytest.approx(0.05)
    assert r["verdict"] == "fail: tracking RMSE 0.050 m above the goal 0.010 m"


def test_log_errors_reach_the_report(tmp_path):
    log = FlightLog(tmp_path / "log", chunk_ticks=2, spool_path="/dev/full")
    for k in range(10):
        log.tick(t=0.02 * k, streaming=1.0)
    log.close()
    log.save({"outcome": OK})
    r = write_report(tmp_path / "log", plots=False)
    assert len(r["log_errors"]) >= 1 and "No space left" in r["log_errors"][0]
    assert json.loads((tmp_path / "log" / "report.json").read_text())["log_errors"] == r["log_errors"]


def _blob(centre):
    """A 41x41 grid over [-10, 10]^2 whose mass sits within 1 m of ``centre``."""
    n = np.arange(41) * 0.5 - 10.0
    nn, ee = np.meshgrid(n, n, indexing="ij")
    v = ((nn - centre[0]) ** 2 + (ee - centre[1]) ** 2 <= 1.0).astype(float)
    return GridMap(v, (-10.0, -10.0), 0.5)


def test_each_map_scored_over_its_own_time(tmp_path):
    # Both maps hold their mass around (5, 5); the vehicle flies there while map A is in
    # force, then far away at (-5, -5) once map B replaces it: A is covered, B is not.
    log = FlightLog(tmp_path)
    log.map_used(0.0, _blob((5.0, 5.0)))
    log.map_used(10.0, _blob((5.0, 5.0)))
    for k in range(400):
        t = 0.05 * k
        c = (5.0, 5.0) if t < 10.0 else (-5.0, -5.0)
        a = 0.05 * k
        log.tick(t=t, position=(c[0] + 0.5 * np.cos(a), c[1] + 0.5 * np.sin(a), -1.0), surveying=1.0, streaming=1.0)
    log.save({"outcome": OK, "config": {"planner": {"sensor_radius_m": 1.0}}})
    s = build_report(read_flight_log(tmp_path))["surveillance_score"]
    a, b = s["per_map"]
    assert (a["from_t"], a["to_t"], b["from_t"], b["to_t"]) == (0.0, 10.0, 10.0, None)
    assert a["trajectory"] > 0.95 and b["trajectory"] < 0.01
    assert s["trajectory"] == pytest.approx(a["trajectory"] + b["trajectory"])


def test_companion_report_prints_the_verdict_and_gaps(tmp_path, capsys):
    from companion.cli import main

    _flight(tmp_path, {"hover_source": "ATTITUDE_TARGET"}, gap_at=30)
    assert main(["report", str(tmp_path), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "verdict: pass" in out
    assert "max 0.100 s (5.0 pose periods)" in out
    assert "hover thrust final 0.359 (source: ATTITUDE_TARGET)" in out


def test_figures_include_the_setpoint_gaps(tmp_path):
    _flight(tmp_path, gap_at=30)
    r = write_report(tmp_path, plots=True)
    names = sorted(p.rsplit("/", 1)[-1] for p in r["figures"])
    assert names == ["error.png", "gaps.png", "speed.png", "thrust.png", "top_view.png"]
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)
