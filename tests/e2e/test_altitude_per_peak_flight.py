"""Issue 15, altitude per peak: a flight through the stub with the down camera and
``sensor.altitude_per_peak`` (configs/scenarios/down_camera_per_peak.yaml). The planned
altitudes reach the vehicle: the waypoints change altitude within the limits at the bounded
slope, the vehicle flies them (close to the follower's target vertically) and the flight ends
without a failsafe (the envelope's ceiling follows the plan)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.logs.flightlog import read_flight_log
from testkit.launch import fly_scenario


@pytest.mark.timeout(300)
def test_the_down_camera_flies_the_altitude_planned_per_peak(configs_dir, tmp_path):
    run = fly_scenario(configs_dir / "scenarios" / "down_camera_per_peak.yaml", tmp_path / "alt", timeout_s=240)
    assert run.returncode == 0, f"exit {run.returncode}\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    r = run.report
    assert r["landed"] and r["disarmed"] and r["failsafes"] == []
    wp = np.genfromtxt(run.log_dir / "waypoints.csv", delimiter=",", names=True, dtype=None, encoding=None)
    h = -np.asarray(wp["down"], dtype=float)
    xy = np.stack([wp["north"], wp["east"]], axis=1).astype(float)
    assert h.min() >= 0.8 - 1e-6 and h.max() <= 3.0 + 1e-6
    assert h.max() - h.min() > 0.2  # the plan changed altitude between peaks
    dz, dxy = np.abs(np.diff(h)), np.hypot(*np.diff(xy, axis=0).T)
    assert np.all(dz <= 0.25 * dxy + 1e-6)
    rec = read_flight_log(run.log_dir)
    s = rec.ticks["surveying"] > 0.5
    flown, target = -rec.ticks["position"][s, 2], -rec.ticks["target_position"][s, 2]
    assert np.abs(flown - target).max() < 0.2
    assert flown.max() - flown.min() > 0.2
