"""Issue 15: what a flight takes from the sensor config (altitude, speed cap) and `companion run`'s edge."""

import dataclasses

import pytest

from companion.config import CompanionConfig, FollowerConfig, MissionConfig
from companion.sensor import Camera, Disc
from companion.sensor.build import best_altitude, flight_config
from companion.sensor.settings import SensorConfig


def test_the_disc_flies_the_mission_as_configured():
    cfg = CompanionConfig()
    out, sensor, notes = flight_config(cfg)
    assert out == cfg and sensor == Disc(cfg.planner.sensor_radius_m) and notes == []


def test_a_camera_sets_the_survey_altitude_and_caps_the_speed():
    s = SensorConfig(model="camera", max_useful_speed=0.5, half_range_m=3.0, altitude_m=1.5)
    cfg = CompanionConfig(sensor=s, mission=MissionConfig(altitude_m=1.0), follower=FollowerConfig(v_des=0.7))
    out, sensor, notes = flight_config(cfg)
    assert isinstance(sensor, Camera) and sensor.altitude_m == 1.5
    assert out.mission.altitude_m == 1.5 and out.follower.v_des == 0.5 and len(notes) == 2
    # the cap can be switched off; a useful speed above v_des changes nothing
    out2, _, _ = flight_config(dataclasses.replace(cfg, sensor=dataclasses.replace(s, cap_speed=False)))
    assert out2.follower.v_des == 0.7
    out3, _, _ = flight_config(dataclasses.replace(cfg, sensor=dataclasses.replace(s, max_useful_speed=3.0)))
    assert out3.follower.v_des == 0.7


def test_choose_altitude_flies_the_best_altitude():
    s = SensorConfig(model="camera", half_range_m=4.0, choose_altitude=True, min_altitude_m=0.5, max_altitude_m=20.0)
    out, sensor, _ = flight_config(CompanionConfig(sensor=s))
    assert out.mission.altitude_m == pytest.approx(best_altitude(sensor, (0.5, 20.0))) == sensor.altitude_m
    assert 0.5 < out.mission.altitude_m < 20.0


def test_run_refuses_a_range_sensor_flown_too_high(tmp_path, capsys):
    from companion.cli import main

    p = tmp_path / "c.yaml"
    p.write_text("mission: {altitude_m: 3.0}\nsensor: {model: range, range_max_altitude_m: 2.0}\n")
    rc = main(["run", "--config", str(p), "--log-dir", str(tmp_path / "log"), "--url", "udp://:14999"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "range_max_altitude_m" in err[0]


def test_sensor_looks_reaches_the_model():
    from companion.sensor.build import build_sensor

    assert SensorConfig().looks == "passes"
    for model in ("camera", "range"):
        for looks in ("passes", "best"):
            s = build_sensor(SensorConfig(model=model, looks=looks, altitude_m=1.0), 1.0, 1.0)
            assert s.looks == looks and s.at_altitude(1.2).looks == looks
