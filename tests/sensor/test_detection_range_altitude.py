"""Issue 15: the detection model, the range sensor, the altitude decision and the config."""

import math

import numpy as np
import pytest

from companion.config import ConfigError, load_config
from companion.sensor import (Camera, Detection, Disc, RangeSensor, altitude_for_budget, best_altitude, effective_width,
                              max_useful_speed, predicted_detection)
from companion.sensor.build import build_sensor, survey_altitude
from companion.sensor.settings import SensorConfig


def test_detection_falls_with_range_incidence_and_speed():
    d = Detection(p_max=0.8, half_range_m=5.0, incidence_exponent=2.0, max_useful_speed=3.0)
    assert d.probability(0.0, 0.0) == pytest.approx(0.8)
    assert d.probability(5.0, 0.0) == pytest.approx(0.4)  # half at the half range
    assert d.probability(0.0, math.radians(60)) == pytest.approx(0.8 * 0.25)  # cos^2(60) = 1/4
    assert d.probability(0.0, 0.0, 3.0) == pytest.approx(0.8)  # full up to the useful speed
    assert d.probability(0.0, 0.0, 4.5) == pytest.approx(0.4)  # half way to 2 v_max
    assert d.probability(0.0, 0.0, 6.0) == 0.0
    r = np.linspace(0, 50, 30)
    assert np.all(np.diff(d.probability(r, 0.0)) < 0)


@pytest.mark.parametrize("kw", [{"p_max": 0.0}, {"p_max": 1.5}, {"half_range_m": 0.0}, {"max_useful_speed": -1.0},
                                {"incidence_exponent": -1.0}])
def test_bad_detection_parameters_are_refused(kw):
    with pytest.raises(ValueError):
        Detection(**kw)


def test_range_sensor_sees_a_disc_only_below_its_max_altitude():
    s = RangeSensor(0.5, max_altitude_m=2.0, detection=Detection(p_max=0.7, max_useful_speed=1.0), altitude_m=1.0)
    pts = np.array([0.0, 0.3, 0.9])
    assert s.weights(pts, 0 * pts, 1e-6) == pytest.approx([0.7, 0.7, 0.0])
    assert s.at(2.5).weights(pts, 0 * pts, 1e-6) == pytest.approx([0.0, 0.0, 0.0])
    assert s.at(1.0, speed=1.5).weights(pts, 0 * pts, 1e-6) == pytest.approx([0.35, 0.35, 0.0])
    assert s.swath == 1.0 and max_useful_speed(s) == 1.0 and max_useful_speed(Disc(1.0)) == math.inf
    assert float(s.swept(np.array(0.0), np.array(1.2), np.array([0.0, 2.0]))) == pytest.approx(0.7)


def test_effective_width_of_a_disc_is_its_diameter():
    assert effective_width(Disc(2.0)) == pytest.approx(4.0, rel=0.02)


def test_best_altitude_trades_width_against_detection():
    """W(h) of a down camera with p = 1 / (1 + (R/R_half)^2): by hand W(h) ~ 2 h tan(30) for
    h << R_half and falls like 1/h above; the best altitude is interior and beats both limits."""
    cam = Camera(60, 45, 0.0, detection=Detection(half_range_m=4.0), altitude_m=1.0)
    h = best_altitude(cam, (0.5, 20.0))
    assert 0.5 < h < 20.0
    w = lambda a: effective_width(cam.at(a))
    assert w(h) >= max(w(0.5), w(20.0), w(h * 0.8), w(h * 1.25))
    # no range fall-off: the widest (highest) is best
    flat = Camera(60, 45, 0.0, altitude_m=1.0)
    assert best_altitude(flat, (1.0, 8.0)) == pytest.approx(8.0, rel=1e-3)
    # a pose-independent disc: the lowest
    assert best_altitude(Disc(1.0), (2.0, 5.0)) == 2.0
    with pytest.raises(ValueError):
        best_altitude(cam, (5.0, 2.0))


def test_altitude_for_budget_sees_wide_on_spread_mass_and_well_on_a_point():
    """All the mass in one cell: any swath covers it, so the best look wins (the lowest
    altitude, p falls with range); mass spread wider than any swath: the prediction is
    proportional to W(h), so the per-metre best (``best_altitude``) wins."""
    cam = Camera(60, 45, 0.0, detection=Detection(half_range_m=4.0), altitude_m=1.0)
    point = np.zeros(10_000)
    point[17] = 3.0
    assert altitude_for_budget(cam, point, 0.01, 50.0, (0.5, 20.0)) == 0.5
    assert predicted_detection(cam, point, 0.01, 50.0, 0.5) == pytest.approx(effective_width(cam.at(0.5)) / cam.at(0.5).swath)
    spread = np.ones(10_000_000)  # 10 km^2 of 1 m^2 cells, a 10 km path (unsaturated)
    h = altitude_for_budget(cam, spread, 1.0, 1e4, (0.5, 20.0), candidates=196)
    assert h == pytest.approx(best_altitude(cam, (0.5, 20.0)), abs=0.11)
    w = effective_width(cam.at(h))
    a = 0.7 * cam.at(h).swath * 1e4 + cam.at(h).area  # the planner's share of the swept area
    assert predicted_detection(cam, spread, 1.0, 1e4, h) == pytest.approx(w / cam.at(h).swath * a / 1e7)
    assert altitude_for_budget(Disc(1.0), point, 0.01, 50.0, (2.0, 5.0)) == 2.0
    with pytest.raises(ValueError):
        altitude_for_budget(cam, np.zeros(10), 1.0, 10.0, (1.0, 2.0))


def test_best_altitude_of_a_range_sensor_stays_below_its_ceiling():
    s = RangeSensor(0.5, max_altitude_m=3.0, altitude_m=1.0)
    assert best_altitude(s, (1.0, 10.0)) <= 3.0


def test_sensor_config_builds_each_model(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("sensor:\n  model: camera\n  mount_pitch_deg: 20\n  half_range_m: 3\n  altitude_m: 2\n")
    cfg = load_config(p)
    cam = build_sensor(cfg.sensor, cfg.planner.sensor_radius_m, cfg.mission.altitude_m)
    assert isinstance(cam, Camera) and cam.altitude_m == 2.0 and math.degrees(cam.mount_pitch) == pytest.approx(20)
    assert isinstance(build_sensor(SensorConfig(), 1.5, 1.0), Disc)
    rs = build_sensor(SensorConfig(model="range", range_max_altitude_m=2.0), 1.0, 1.0)
    assert isinstance(rs, RangeSensor) and rs.altitude_m == 1.0  # the mission's altitude
    with pytest.raises(ValueError, match="range_max_altitude_m"):
        build_sensor(SensorConfig(model="range", range_max_altitude_m=2.0), 1.0, 5.0)
    chosen = survey_altitude(SensorConfig(model="camera", half_range_m=4.0, choose_altitude=True,
                                          min_altitude_m=0.5, max_altitude_m=20.0), 1.0)
    assert chosen == pytest.approx(best_altitude(Camera(60, 45, 0.0, detection=Detection(half_range_m=4.0)), (0.5, 20.0)))


@pytest.mark.parametrize("text, key", [("sensor:\n  model: kamera\n", "sensor.model"),
                                       ("sensor:\n  hfov_deg: 200\n", "sensor.hfov_deg"),
                                       ("sensor:\n  min_altitude_m: 9\n  max_altitude_m: 2\n", "sensor.min_altitude_m"),
                                       ("sensor:\n  yaw_mode: spin\n", "sensor.yaw_mode"),
                                       ("sensor:\n  yaw_rate_deg_s: 0\n", "sensor.yaw_rate_deg_s"),
                                       ("sensor:\n  yaw_lead_s: -1\n", "sensor.yaw_lead_s")])
def test_bad_sensor_config_names_the_key(tmp_path, text, key):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=key):
        load_config(p)


@pytest.mark.parametrize("name", ["down_camera", "forward_camera", "gas_sensor", "thermal_best_altitude"])
def test_shipped_sensor_examples_load_and_build(name):
    import importlib.resources

    with importlib.resources.as_file(importlib.resources.files("companion.configs") / "sensors" / f"{name}.yaml") as p:
        cfg = load_config(p)
    model = build_sensor(cfg.sensor, cfg.planner.sensor_radius_m, cfg.mission.altitude_m)
    assert model.swath > 0 and model.area > 0
    if cfg.sensor.choose_altitude:
        assert cfg.sensor.min_altitude_m <= model.altitude_m <= cfg.sensor.max_altitude_m
