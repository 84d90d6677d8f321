"""Issue 15: a flight through the stub with a forward-pitched, body-fixed camera.

The nose follows the path (``sensor.yaw_mode: path``, rate- and acceleration-limited, the
setpoint led by the autopilot's yaw lag): the vehicle's yaw stays within 5 deg of the planned
yaw (from the tick log), the survey is flown at the sensor's altitude, report.json scores the
expected detected mass with the camera beside the disc's figure, and `companion report` draws
the footprints flown (``footprints.png``).
"""

from __future__ import annotations

import numpy as np
import pytest

from companion.logs.flightlog import read_flight_log
from testkit.launch import fly_scenario


@pytest.mark.timeout(300)
def test_forward_camera_flight_tracks_the_planned_yaw_and_scores_with_the_model(configs_dir, tmp_path):
    run = fly_scenario(configs_dir / "scenarios" / "forward_camera.yaml", tmp_path / "fwd", timeout_s=240)
    assert run.returncode == 0, f"exit {run.returncode}\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}"
    r = run.report
    assert r["landed"] and r["disarmed"] and r["failsafes"] == []
    yaw = r["yaw_tracking"]
    assert yaw["setpoint_span_deg"] > 180.0  # the nose really turned with the path
    assert yaw["max_deg"] <= 5.0, yaw
    score = r["surveillance_score"]
    assert "Camera(" in score["sensor"] and 0.0 < score["expected_detected"] <= 1.0
    assert 0.0 < score["trajectory"] <= 1.0  # the disc's figure, for comparison
    rec = read_flight_log(run.log_dir)
    surveying = rec.ticks["surveying"] > 0.5
    assert np.median(-rec.ticks["position"][surveying, 2]) == pytest.approx(1.5, abs=0.05)  # the sensor's altitude
    png = run.log_dir / "footprints.png"
    png.unlink()
    from companion.cli import main

    assert main(["report", str(run.log_dir)]) == 0
    assert png.is_file() and png.stat().st_size > 10_000
