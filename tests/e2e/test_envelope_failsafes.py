"""The envelope through the stub: each failsafe kind ends the flight in a hold, a landing and
exit status 1, with the kind in the report's failsafe record (issue 11, item 3).

Each limit is set so that this flight must break it: a path limit of 1 mm (once the hand-over
blend is done and the follower has converged), a ceiling below the mission altitude, and a
map whose bounds (plus margin) leave the take-off point outside the geofence.
"""

from __future__ import annotations

import json

import pytest

from testkit.launch import fly_scenario

CASES = {
    "envelope_vertical": "mission: {envelope: {vertical_m: 0.001}}\n",
    "envelope_horizontal": "mission: {envelope: {horizontal_m: 0.001}}\n",
    "ceiling": "mission: {envelope: {ceiling_margin_m: -0.5}}\n",
}

_FAR_MAP = """type: gaussian_mixture
bounds: [6, 16, 6, 16]
components:
  - {weight: 1.0, mean: [11.0, 11.0], std: [1.5, 1.5]}
"""


def _check_failsafe(run, kind: str) -> None:
    out = run.stdout[-2000:] + run.stderr[-2000:]
    assert run.returncode == 1, f"{kind}: exit {run.returncode}\n{out}"
    r = run.report
    assert r is not None, out
    kinds = [f.get("failsafe_kind") for f in r["failsafes"]]
    assert kinds == [kind], (kinds, out)
    assert r["failsafes"][0]["action"] == "hold"
    assert r["landed"] and r["disarmed"], r
    events = json.loads((run.log_dir / "events.json").read_text())
    messages = [e["message"] for e in events]
    assert "landing" in messages and "landed and disarmed" in messages


@pytest.mark.timeout(240)
@pytest.mark.parametrize("kind", sorted(CASES))
def test_path_and_ceiling_limits_hold_land_and_exit_1(kind, configs_dir, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(CASES[kind])
    run = fly_scenario(configs_dir / "scenarios" / "test1_circle.yaml", tmp_path / kind,
                       companion_args=["--config", str(cfg)], timeout_s=200)
    _check_failsafe(run, kind)


@pytest.mark.timeout(240)
def test_geofence_from_the_map_bounds_holds_lands_and_exits_1(tmp_path):
    (tmp_path / "far.yaml").write_text(_FAR_MAP)
    scenario = tmp_path / "far_scenario.yaml"
    scenario.write_text(
        "name: far\nstart: [7.0, 7.0]\nmap: far.yaml\n"
        "companion:\n  mission: {altitude_m: 1.0, duration_s: 20.0, envelope: {geofence_margin_m: 1.0}}\n")
    run = fly_scenario(scenario, tmp_path / "geofence", timeout_s=200)
    _check_failsafe(run, "geofence")
