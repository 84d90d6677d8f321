"""Issue 15, altitude per peak: each spiral's altitude from the sensor model and its peak, the
rings a swath at that altitude apart, a bounded climb between peaks, the plan's footprint
seen from the planned altitude."""

import dataclasses
import math

import numpy as np
import pytest

from companion.config import PlannerConfig
from companion.maps import GaussianMixture
from companion.planner import WaypointGenerator
from companion.planner.altitude_plan import AltitudeField, AltitudePlan
from companion.sensor import Camera, Detection, Disc, effective_width, predicted_detection

LIMITS = (0.5, 5.0)


def camera(h0: float = 1.5) -> Camera:
    det = Detection(p_max=1.0, half_range_m=3.0, incidence_exponent=1.0, max_useful_speed=2.0)
    return Camera(60.0, 45.0, 0.0, False, det, altitude_m=h0)


def peak(sigma: float, half: float = 30.0, at=(0.0, 0.0)) -> GaussianMixture:
    return GaussianMixture([1.0], [list(at)], [np.eye(2) * sigma**2], (-half, half, -half, half))


def _neighbourhood(plan, umap, centre, n=201):
    g = np.linspace(-plan.radius_m, plan.radius_m, n)
    dn, de = np.meshgrid(g, g, indexing="ij")
    vals = umap.value(np.stack([dn + centre[0], de + centre[1]], axis=-1)) * (np.hypot(dn, de) <= plan.radius_m)
    return vals * (g[1] - g[0]) ** 2, (g[1] - g[0]) ** 2


def test_a_narrow_peak_is_surveyed_low_and_a_wide_one_higher_as_the_model_predicts():
    """A peak of sigma 0.2 m lies within the footprint's area at any altitude: the best mean
    look across the swath wins, and it falls with the altitude (slant range, incidence), so the
    lowest altitude. A peak of sigma 4 m is not covered by the per-peak budget from low: a
    higher one sees more of it, and its predicted detection (finer sampling than the plan's)
    beats the lowest altitude's and the configured one's."""
    cam = camera()
    plan = AltitudePlan(cam, LIMITS, speed=0.7)
    mean = [effective_width(cam.at(h, (0, 0, 0), 0.7)) / cam.at(h, (0, 0, 0), 0.7).swath for h in (0.5, 1.5, 3.0)]
    assert mean[0] > mean[1] > mean[2]  # the look worsens with altitude
    narrow = plan.for_peak(peak(0.2), (0.0, 0.0))
    wide = plan.for_peak(peak(4.0), (0.0, 0.0))
    assert narrow == pytest.approx(LIMITS[0])
    assert wide > 1.5
    mass, area = _neighbourhood(plan, peak(4.0), (0.0, 0.0))
    pd = lambda h: predicted_detection(cam, mass, area, plan.peak_length_m, h, 0.7)  # noqa: E731
    assert pd(wide) > pd(LIMITS[0]) and pd(wide) > pd(1.5)


def test_the_spiral_at_a_peak_has_its_altitude_and_rings_a_swath_at_it_apart():
    cam = camera()
    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    for sigma in (0.3, 4.0):
        umap = peak(sigma, half=12.0)
        plan = AltitudePlan(cam, LIMITS, speed=0.7)
        gen = WaypointGenerator(umap, cfg, start=(3.0, 2.0), footprint=cam, altitude_plan=plan)
        while not gen.spirals() and not gen.done:
            gen.next_waypoint()
        spiral = gen.spirals()[0][0]
        h = plan.for_peak(gen.surface, spiral.center)
        assert plan.target_m == pytest.approx(h)
        assert spiral.radius_step == pytest.approx(cam.at_altitude(h).swath)
        if sigma == 0.3:
            assert h == pytest.approx(LIMITS[0])
        else:
            assert h > 1.5
        alts = [gen.next_waypoint().altitude_m for _ in range(200)]
        assert alts[-1] == pytest.approx(h)  # reached on the spiral


def test_the_altitude_changes_gradually_between_peaks():
    """Two peaks of different widths: the altitude flown moves towards each one's by at most
    ``max_slope`` per metre flown horizontally and ``max_step_m`` per waypoint."""
    umap = GaussianMixture([0.5, 0.5], [[-6.0, -6.0], [6.0, 6.0]], [np.eye(2) * 0.09, np.eye(2) * 9.0],
                           (-12.0, 12.0, -12.0, 12.0))
    cfg = dataclasses.replace(PlannerConfig(), mode="coverage")
    plan = AltitudePlan(camera(), LIMITS, max_slope=0.2, max_step_m=0.15, speed=0.7)
    gen = WaypointGenerator(umap, cfg, start=(-6.0, -5.0), footprint=camera(), altitude_plan=plan)
    wps = [gen.next_waypoint() for _ in range(1500)]
    xy = np.array([w.xy for w in wps])
    z = np.array([w.altitude_m for w in wps])
    assert np.all(np.isfinite(z)) and z.min() >= LIMITS[0] - 1e-9 and z.max() <= LIMITS[1] + 1e-9
    dz, dh = np.abs(np.diff(z)), np.hypot(*np.diff(xy, axis=0).T)
    assert np.all(dz <= 0.2 * dh + 1e-9) and np.all(dz <= 0.15 + 1e-9)
    assert z.max() - z.min() > 0.5  # it did change altitude between the peaks
    assert len(gen.spirals()) >= 2


def test_without_a_plan_the_waypoints_carry_no_altitude():
    gen = WaypointGenerator(peak(1.0, 8.0), dataclasses.replace(PlannerConfig(), mode="coverage"), start=(1.0, 1.0),
                            footprint=camera())
    assert all(gen.next_waypoint().altitude_m is None for _ in range(30))


def test_the_plan_footprint_is_seen_from_the_planned_altitude():
    """A segment planned at 3 m marks the swath seen from 3 m (tan 30 deg * 3 = 1.73 m each
    side), wider than the field's own footprint at 1 m (0.58 m)."""
    cam = camera(1.0)
    f = AltitudeField((-10, 10, -10, 10), cam, cell=0.05)
    f.add_segment([-4.0, 0.0], [4.0, 0.0], cam.at_altitude(3.0))
    f.commit()
    assert f.value_at([0.0, 1.4]) > 0.3
    g = AltitudeField((-10, 10, -10, 10), cam, cell=0.05)
    g.add_segment([-4.0, 0.0], [4.0, 0.0])
    g.commit()
    assert g.value_at([0.0, 1.4]) == 0.0


def test_the_disc_has_no_altitude_to_choose():
    with pytest.raises(ValueError, match="altitude_per_peak"):
        AltitudePlan(Disc(1.0), LIMITS)
    with pytest.raises(ValueError, match="min_altitude_m"):
        AltitudePlan(camera(), (2.0, 1.0))


def test_the_config_switch_builds_the_plan_and_refuses_the_disc():
    from companion.config import CompanionConfig
    from companion.planner.altitude_plan import altitude_plan_for
    from companion.sensor.build import flight_config
    from companion.sensor.settings import SensorConfig

    cfg = SensorConfig(model="camera", altitude_m=1.5, altitude_per_peak=True, min_altitude_m=0.8,
                       max_altitude_m=3.0, altitude_slope=0.1)
    plan = altitude_plan_for(cfg, camera(), 0.7)
    assert plan.limits == (0.8, 3.0) and plan.max_slope == 0.1 and plan.start_m == 1.5
    assert altitude_plan_for(dataclasses.replace(cfg, altitude_per_peak=False), camera()) is None
    disc = dataclasses.replace(CompanionConfig(), sensor=SensorConfig(altitude_per_peak=True))
    with pytest.raises(ValueError, match="sensor.altitude_per_peak"):
        flight_config(disc)
