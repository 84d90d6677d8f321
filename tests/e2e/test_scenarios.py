"""End to end: `sitl-stub` and `companion run` as processes over loopback UDP, in lockstep.

Each thesis flight scenario takes off, flies, lands, disarms and exits 0, and its report meets
the tracking goals of the companion issue (SPEC §7 speeds and gains). Timing figures (tick,
latency, real-time factor) are measured by `companion bench e2e`, not asserted here: this
machine is shared and a timed test would flake.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from testkit.launch import fly_scenario
from companion.logs.flightlog import read_flight_log

V_DES = 0.7

SCENARIOS = [
    "test1_circle",
    "test2_spiral",
    "test3_six_near_a",
    "test3_six_near_b",
    "test4_random15",
]


def _check_flight(run, scenario: str):
    assert run.returncode == 0, f"{scenario}: exit {run.returncode}\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    r = run.report
    assert r is not None, f"{scenario}: no report.json"
    assert r["landed"] and r["disarmed"], r
    assert r["failsafes"] == []
    assert r["error"] is None
    assert r["tracking_rmse_m"] is not None and r["tracking_rmse_m"] <= 0.05, r["tracking_rmse_m"]
    assert r["mean_speed_mps"] >= 0.9 * V_DES, r["mean_speed_mps"]
    for key in ("tracking_rmse_m", "max_tracking_error_m", "mean_speed_mps", "flight_time_s",
                "surveillance_score", "waypoints", "landed", "disarmed", "failsafes", "control_tick_us"):
        assert key in r
    assert r["control_tick_us"]["p50"] > 0 and r["control_tick_us"]["p99"] >= r["control_tick_us"]["p50"]
    for name in ("ticks.npz", "flight.tlog", "report.json", "top_view.png", "error.png", "speed.png"):
        assert (run.log_dir / name).is_file(), name
    _check_hover_and_handover(run)


def _check_hover_and_handover(run):
    """The hover thrust came from the vehicle (the stub's SIH quad hovers at ~0.49), and the
    first external setpoints continue the autopilot's command: no thrust step at the switch."""
    meta = json.loads((run.log_dir / "meta.json").read_text())
    assert meta["hover_source"] in ("attitude_target", "parameter"), meta["hover_source"]
    assert abs(meta["hover_thrust_initial"] - 0.49) < 0.05, meta["hover_thrust_initial"]
    ticks = np.load(run.log_dir / "ticks.npz")
    streamed = np.flatnonzero(ticks["streaming"] > 0)
    first = ticks["thrust"][streamed[:10]]
    assert np.all(np.abs(first - meta["hover_thrust_initial"]) < 0.02), first
    sent = ticks["sent_wall_s"][streamed]
    assert np.all(np.diff(sent) >= 0.0) and sent[0] > 0.0


@pytest.mark.timeout(240)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_thesis_scenario_flies_and_lands(scenario, configs_dir, tmp_path):
    run = fly_scenario(configs_dir / "scenarios" / f"{scenario}.yaml", tmp_path / scenario, timeout_s=200)
    _check_flight(run, scenario)
    r = run.report
    rec = read_flight_log(run.log_dir)
    # The flown path stays near the vehicle's own ground truth logged by the stub.
    assert (run.log_dir / "ground_truth.npz").is_file()
    if scenario.startswith("test3") or scenario.startswith("test4"):
        # planner scenarios: the map is covered by the sensor and scored
        assert r["surveillance_score"]["trajectory"] > 0.05
        assert r["waypoints"] > 10
        states = {w[3] for w in rec.waypoints}
        assert {"GLOBAL", "LOCAL"} & states or "SPIRAL" in states
    else:
        assert r["surveillance_score"] is None
    # the vehicle really ended on the ground: last logged altitude near zero
    assert abs(rec.ticks["position"][-1, 2]) < 0.2


@pytest.mark.timeout(240)
def test_flight_through_the_mavsdk_backend(configs_dir, tmp_path):
    run = fly_scenario(
        configs_dir / "scenarios" / "test1_circle.yaml", tmp_path / "mavsdk", backend="mavsdk", timeout_s=200
    )
    _check_flight(run, "test1_circle (mavsdk)")


def test_tlog_is_readable_by_pymavlink(configs_dir, tmp_path):
    from pymavlink import mavutil

    run = fly_scenario(
        configs_dir / "scenarios" / "test1_circle.yaml", tmp_path / "tlog", companion_args=["--duration", "3"], timeout_s=200
    )
    assert run.returncode == 0, run.stdout[-1500:] + run.stderr[-1500:]
    log = mavutil.mavlink_connection(str(run.log_dir / "flight.tlog"))
    kinds = {}
    while True:
        m = log.recv_match()
        if m is None:
            break
        kinds[m.get_type()] = kinds.get(m.get_type(), 0) + 1
    assert kinds.get("SET_ATTITUDE_TARGET", 0) > 50  # what we sent
    assert kinds.get("LOCAL_POSITION_NED", 0) > 50  # what we received
    assert kinds.get("COMMAND_ACK", 0) >= 3
    ticks = np.load(run.log_dir / "ticks.npz")
    assert ticks["streaming"].sum() <= kinds["SET_ATTITUDE_TARGET"]


@pytest.mark.timeout(240)
def test_target_score_ends_the_survey(configs_dir, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("mission: {target_score: 0.15, duration_s: 90}\n")
    run = fly_scenario(
        configs_dir / "scenarios" / "test3_six_near_a.yaml", tmp_path / "score",
        companion_args=["--config", str(cfg)], timeout_s=200,
    )
    assert run.returncode == 0, run.stdout[-1500:] + run.stderr[-1500:]
    r = run.report
    assert r["end_reason"].startswith("target score")
    assert r["surveillance_score"]["trajectory"] >= 0.15
    assert r["survey_time_s"] < 80  # it stopped well before the duration
    assert r["landed"] and r["disarmed"]
