"""Field scale through the stub (issue 19): a GeoTIFF given without --home is placed from the
stub's HOME_POSITION at connect (the stub's home is configurable), and the vehicle's limits read
at connect cap the follower (the stub's MPC_XY_VEL_MAX lowered below the scenario's v_des)."""

from __future__ import annotations

import pytest
import yaml

from testkit.launch import fly_scenario

HOME = (34.0936, -118.6017, 310.0)


@pytest.mark.timeout(300)
def test_field_map_placed_from_the_vehicles_home_and_limits_respected(configs_dir, tmp_path):
    stub_cfg = tmp_path / "stub.yaml"
    stub_cfg.write_text(yaml.safe_dump({
        "autopilot": {"home_lat_deg": HOME[0], "home_lon_deg": HOME[1], "home_alt_m": HOME[2]},
        "control": {"vel_xy_max": 6.0},
    }))
    run = fly_scenario(configs_dir / "scenarios" / "field_topanga_calm.yaml", tmp_path / "log",
                       stub_args=["--airframe", "x500_field", "--config", str(stub_cfg)],
                       companion_args=["--duration", "12"], timeout_s=280)
    assert run.returncode == 0, f"exit {run.returncode}\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    r = run.report
    place = r["map_placement"]
    assert place["home"]["source"] == "HOME_POSITION"
    assert place["home"]["lat_deg"] == pytest.approx(HOME[0], abs=1e-6)
    assert place["home"]["lon_deg"] == pytest.approx(HOME[1], abs=1e-6)
    assert place["home"]["alt_m"] == pytest.approx(HOME[2], abs=0.01)
    assert place["home_inside"] and place["max_projection_error_m"] < 0.01
    b = place["local_bounds"]
    assert b[0] < -450 and b[1] > 450 and b[2] < -450 and b[3] > 450
    limits = r["vehicle_limits"]
    assert limits["params"]["MPC_XY_VEL_MAX"] == pytest.approx(6.0)
    assert limits["follower"]["v_des"] == pytest.approx(6.0)  # the scenario asks 8
    assert any("v_des 8 is above" in note for note in limits["capped"])
    assert r["mean_speed_mps"] <= 6.3
    assert r["landed"] and r["disarmed"] and r["failsafes"] == []
    assert "placed from the vehicle's home" in run.stdout
