"""The field scenarios' stub side (issue 19) is a valid stub config: airframe, home, wind."""

from __future__ import annotations

import math

import pytest

from sitl_stub.config import load_sim_config
from testkit.bench.field import SCENARIOS, stub_arguments


@pytest.mark.parametrize("name", SCENARIOS)
def test_field_scenario_stub_side_loads(name, configs_dir, tmp_path):
    args = stub_arguments(configs_dir / "scenarios" / f"{name}.yaml", tmp_path)
    assert args[:2] == ["--airframe", "x500_field"]
    cfg = load_sim_config(args[3], airframe=args[1])
    assert cfg.vehicle.drag_linear == pytest.approx(0.45) and cfg.vehicle.mass_kg == pytest.approx(2.0)
    assert (cfg.autopilot.home_lat_deg, cfg.autopilot.home_lon_deg) == pytest.approx((34.0936, -118.6017))
    wind = math.hypot(*cfg.disturbances.wind_mean_ned[:2])
    if name.endswith("calm"):
        assert wind == 0.0 and cfg.disturbances.wind_gust_std == 0.0
    else:
        assert wind == pytest.approx(5.0) and cfg.disturbances.wind_gust_std == pytest.approx(1.0)
