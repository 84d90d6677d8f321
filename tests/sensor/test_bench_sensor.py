"""Issue 15: `companion bench coverage --sensor` on a tiny case (the harness, not the figures)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from companion.config import PlannerConfig
from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.spiral import SpiralShape
from companion.sensor import Camera, Detection, Disc, best_altitude, effective_width
from testkit.bench.sensor_coverage import METHODS, Bench, flown_sensor, flown_yaw, run_sensor, summarize
from testkit.bench.sensor_models import FIELD_HALF_RANGE_M, field_cases, scale_of, sensor_model

THESIS = scale_of("thesis")


def test_sensor_bench_scores_every_method_with_the_model_at_its_altitude():
    gm = GaussianMixture.from_std([0.6, 0.4], [[1.0, 1.0], [-2.0, -1.5]], [[1.0, 1.0], [0.8, 1.2]],
                                  bounds=(-4.0, 4.0, -4.0, 4.0))
    cam = sensor_model("forward")
    limits = THESIS.altitude_limits
    chosen = flown_sensor("aware_wmax", cam, limits)
    assert isinstance(chosen, Camera) and chosen.altitude_m == pytest.approx(best_altitude(cam, limits))
    assert flown_sensor("blind", cam, limits) is cam and flown_sensor("aware_wmax", Disc(1.0), limits) == Disc(1.0)
    recs = run_sensor([("tiny", gm, np.array([[3.0, -3.0]]))], cam, Bench(THESIS, 0.7, 20_000), log=lambda _: None)
    (rec,) = recs
    assert set(rec["scores"]) == set(METHODS)
    for m in METHODS:
        s = np.array(rec["scores"][m])
        assert np.all(0 < s) and np.all(s <= 1)
        if m != "aware":  # one run scored at growing budgets (aware flies one plan per budget)
            assert np.all(np.diff(s) >= -1e-12)
    # blind and blind_path fly one path; only the yaw differs (today's constant yaw, the path's)
    assert rec["length_m"]["blind"] == rec["length_m"]["blind_path"]
    assert rec["scores"]["blind"] != rec["scores"]["blind_path"]
    # Koopman's bound is above every method at every budget (and at most 1)
    bound = np.array(rec["bound"])
    assert np.all(bound <= 1.0) and np.all(np.diff(bound) >= 0)
    for m in METHODS:
        assert np.all(np.array(rec["scores"][m]) <= bound + 1e-9), m
    hs = rec["aware_altitudes_m"]
    assert len(hs) == len(s) and all(limits[0] <= h <= limits[1] for h in hs)
    assert hs[0] >= hs[-1]  # a short budget flies at least as high as the full one (wider, worse)
    lines = []
    out = summarize(recs, "forward", cam, Bench(THESIS, 0.7), out=lines.append)
    assert {"aware_vs_blind_gain@25%", "aware_vs_blind_path_gain@25%"} <= set(out["goals"])
    assert any(l.startswith("aware vs blind (today's constant yaw") for l in lines)


def test_only_blind_flies_todays_constant_yaw():
    assert flown_yaw("blind") == 0.0  # follower.yaw_deg's default: north
    assert all(flown_yaw(m) is None for m in METHODS if m != "blind")


def test_a_constant_yaw_sweeps_the_footprints_north_extent_flying_east():
    """A forward camera flown east with the nose held north sweeps a strip as wide as its
    footprint's north-south extent (its trapezoid's length), not its across-track width."""
    cam = Camera(60.0, 45.0, 30.0, False, Detection(), altitude_m=1.5)
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[50.0, 50.0]], bounds=(-10.0, 10.0, -10.0, 10.0))
    path = np.array([[0.0, -6.0], [0.0, 6.0]])
    q = cam.ground_quad(1.5)
    north_extent, east_extent = np.ptp(q[:, 0]), np.ptp(q[:, 1])
    areas = {}
    for yaw in (None, 0.0):
        r = CoverageRaster(gm, cam, 0.05)
        r.score_curve(path, np.array([12.0]), yaw=yaw)
        areas[yaw] = r.covered_area()
    # along the path: the trapezoid turned east, 12 m x its across-track width (the near/far
    # edges' mean) plus one footprint; held north: 12 m x its north extent plus one footprint
    along = cam.at(1.5, (0.0, 0.0, math.pi / 2)).swath
    assert along == pytest.approx(east_extent, rel=1e-9)
    assert areas[None] == pytest.approx(12.0 * along + cam.area, rel=0.03)
    assert areas[0.0] == pytest.approx(12.0 * north_extent + cam.area, rel=0.03)
    with pytest.raises(ValueError, match="yaw must be finite"):
        CoverageRaster(gm, cam, 0.05).score_curve(path, np.array([1.0]), yaw=float("nan"))


def test_sweep_ring_spacing_is_the_effective_sweep_width():
    cam = sensor_model("down")
    machine = SimpleNamespace(config=PlannerConfig(), footprint=cam, altitudes=None)
    fit = SimpleNamespace(shape=SpiralShape(1.0, 1.0, 0.0, False))
    w = effective_width(cam)
    assert 0.5 * cam.swath < w < cam.swath  # p < 1 across the swath: narrower than it
    assert CoveragePolicy().spiral(machine, fit, np.zeros(2)).radius_step == pytest.approx(cam.swath)
    assert CoveragePolicy("sweep").spiral(machine, fit, np.zeros(2)).radius_step == pytest.approx(w)
    with pytest.raises(ValueError, match="ring_spacing"):
        CoveragePolicy("lanes")


def test_field_scale_models_from_the_johnson_criteria():
    # 8 pixels across 0.5 m with a 640-pixel 50 deg lens: 0.5 / (8 * 2 tan(25 deg) / 640)
    assert FIELD_HALF_RANGE_M == pytest.approx(42.89, abs=0.01)
    down, fwd = sensor_model("down", scale="field"), sensor_model("forward", scale="field")
    assert down.altitude_m == fwd.altitude_m == 40.0
    assert down.swath == pytest.approx(2 * 40.0 * math.tan(math.radians(25.0)), rel=1e-9)
    q = fwd.ground_quad(40.0)  # pitched 30 deg, 40 deg vertical FOV: 10..50 deg off nadir
    assert q[:, 0].min() == pytest.approx(40.0 * math.tan(math.radians(10.0)), rel=1e-6)
    assert q[:, 0].max() == pytest.approx(40.0 * math.tan(math.radians(50.0)), rel=1e-6)
    assert sensor_model("disc", scale="field") == Disc(20.0)
    with pytest.raises(ValueError, match="no field-scale range sensor"):
        sensor_model("range", scale="field")
    with pytest.raises(ValueError, match="unknown scale"):
        scale_of("city")
    assert scale_of("field").altitude_limits == (20.0, 120.0) and scale_of("field").speed == 8.0


def test_field_cases_start_at_home_then_seeded():
    cases = field_cases(2024, 2)
    assert [c[0] for c in cases] == ["topanga_raster", "topanga_hotspots"]
    for _, umap, starts in cases:
        b = umap.bounds
        assert b[1] - b[0] > 900 and starts.shape == (2, 2) and np.all(starts[0] == 0.0)
        assert b[0] <= starts[1, 0] <= b[1] and b[2] <= starts[1, 1] <= b[3]


def test_unknown_bench_sensor_is_refused():
    with pytest.raises(ValueError, match="unknown sensor"):
        sensor_model("lidar")


def test_bench_sensor_bad_speed_exits_2(capsys):
    from companion.cli import main

    rc = main(["bench", "coverage", "--sensor", "down", "--speed", "-1", "--no-six-near", "--maps", "1", "--starts", "1"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--speed" in err[0]


def test_bench_field_range_sensor_exits_2(capsys):
    from companion.cli import main

    rc = main(["bench", "coverage", "--sensor", "range", "--scale", "field", "--starts", "1"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "field-scale" in err[0]
