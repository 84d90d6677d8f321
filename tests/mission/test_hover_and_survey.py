"""Where the hover thrust comes from, and the survey as the map's one route in."""

from __future__ import annotations

import asyncio
import time

import numpy as np
import pytest

from companion.config import CompanionConfig
from companion.logs.flightlog import FlightLog
from companion.maps import GaussianMixture
from companion.mavlink_io.pose import Pose
from companion.mission import Survey
from companion.mission.phases import Handover


class HoverVehicle:
    """Poses every 20 ms of vehicle time; the autopilot's mean commanded thrust if any."""

    def __init__(self, commanded=None):
        self.commanded = commanded
        self.t = 5.0
        self.pose = self._pose()

    def _pose(self):
        q = np.array([1.0, 0.0, 0.0, 0.0])
        return Pose(self.t, np.array([0.0, 0.0, -1.0]), np.zeros(3), q, time.monotonic(), 0.0)

    async def next_pose(self, timeout_s=None):
        self.t += 0.02
        self.pose = self._pose()
        await asyncio.sleep(0)
        return self.pose

    def mean_commanded_thrust(self, since_s):
        return self.commanded


class _M:
    def __init__(self, vehicle, parameter=None, config_hover=0.49):
        import dataclasses

        cfg = CompanionConfig()
        self.config = dataclasses.replace(cfg, vehicle=dataclasses.replace(cfg.vehicle, hover_thrust=config_hover))
        self.vehicle = vehicle
        self.hover_parameter = parameter


@pytest.mark.parametrize("commanded, parameter, expected", [
    ((0.12, 25), 0.3, (0.12, "attitude_target")),  # what the autopilot flies wins
    ((0.12, 2), 0.3, (0.3, "parameter")),  # too few samples: MPC_THR_HOVER
    ((0.99, 25), 0.3, (0.3, "parameter")),  # implausible: MPC_THR_HOVER
    (None, None, (0.49, "config")),  # nothing from the vehicle: the config, last
])
def test_hover_thrust_source_order(commanded, parameter, expected):
    v = HoverVehicle(commanded)
    t0 = v.t
    hover, source = asyncio.run(Handover()._hover(_M(v, parameter)))
    assert (round(hover, 6), source) == expected
    assert v.t - t0 >= CompanionConfig().mission.hover_sample_s - 1e-9  # it sampled 0.5 s


def _map():
    return GaussianMixture.from_std([1.0], [[2.0, 1.0]], [[1.5, 1.5]])


def test_the_survey_is_the_maps_one_route_in(tmp_path):
    log = FlightLog(tmp_path)
    cfg = CompanionConfig()
    umap = _map()
    survey = Survey(log, cfg.planner, umap=umap, start_xy=(0.0, 0.0), target_score=0.5)
    assert [t for t, _ in log.maps] == [0.0]  # logged once, at construction (spooled to disk)
    log._rows.join()
    with np.load(log.maps[0][1]) as z:
        assert np.allclose(z["means"], umap.means)
    survey.prepare((9.0, 9.0))  # the start given wins over where the vehicle is
    try:
        assert tuple(survey.start) == (0.0, 0.0)
        deadline = time.monotonic() + 5.0
        wp = None
        while wp is None and time.monotonic() < deadline:
            wp = survey.take()
            time.sleep(0.01)
        assert wp is not None and np.all(np.isfinite(wp.xy))
        before = survey.covered_fraction()
        survey.observe((2.0, 1.0), 1.0)
        survey.observe((2.5, 1.0), 1.1)
        assert survey.covered_fraction() > before
    finally:
        survey.close()


def test_a_planner_that_cannot_be_built_fails_on_the_ground(tmp_path):
    log = FlightLog(tmp_path)

    def broken(start):
        raise ValueError("no such method")

    survey = Survey(log, CompanionConfig().planner, make_source=broken)
    with pytest.raises(ValueError, match="no such method"):
        survey.prepare((0.0, 0.0))
