"""Issue 15: the survey plans with the sensor model and observes the pose flown."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from companion.config import CompanionConfig
from companion.logs.flightlog import FlightLog
from companion.maps import GaussianMixture
from companion.mission import Survey
from companion.mission.observers import SurveyFeed
from companion.mission.waypoints import FixedWaypoints
from companion.sensor import Camera, Detection


def _map():
    return GaussianMixture.from_std([0.7, 0.3], [[2.0, 1.0], [-3.0, -2.0]], [[1.5, 1.5], [1.0, 1.0]],
                                    bounds=(-6.0, 6.0, -6.0, 6.0))


class _Recorder(FixedWaypoints):
    def __init__(self):
        super().__init__([[0.0, 0.0], [1.0, 0.0]])
        self.poses = []

    def observe_pose(self, position_ned, attitude, speed: float = 0.0) -> None:
        self.poses.append((tuple(position_ned), tuple(attitude), speed))


def _wait(cond, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        time.sleep(0.01)
    return cond()


def test_the_pose_flown_reaches_the_planner_and_the_coverage_with_the_camera(tmp_path):
    cam = Camera(60, 45, 30.0, False, Detection(half_range_m=3.0), altitude_m=1.5)
    rec = _Recorder()
    survey = Survey(FlightLog(tmp_path), CompanionConfig().planner, umap=_map(), start_xy=(0.0, 0.0),
                    target_score=0.5, make_source=lambda start: rec, sensor=cam)
    survey.prepare((0.0, 0.0))
    try:
        level = (1.0, 0.0, 0.0, 0.0)
        yawed = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))  # nose east
        assert survey.covered_fraction() == 0.0
        survey.observe_pose((2.0, 1.0, -1.5), level, 0.5, 1.0)
        seen_level = survey.covered_fraction()
        survey.observe_pose((2.0, 1.0, 0.2), level, 0.5, 1.1)  # below the ground: nothing seen
        assert survey.covered_fraction() == seen_level > 0.0
        assert _wait(lambda: len(rec.poses) == 2)
        assert rec.poses[0] == ((2.0, 1.0, -1.5), level, 0.5)  # the attitude from the vehicle, as flown
        # the forward camera looks ahead of the nose: yawed east it sees other ground
        other = Survey(FlightLog(tmp_path / "b"), CompanionConfig().planner, umap=_map(), start_xy=(0.0, 0.0),
                       target_score=0.5, make_source=lambda start: _Recorder(), sensor=cam)
        other.prepare((0.0, 0.0))
        other.observe_pose((2.0, 1.0, -1.5), yawed, 0.5, 1.0)
        ne = other.coverage.coverage.reshape(other.coverage.shape)
        nl = survey.coverage.coverage.reshape(survey.coverage.shape)
        assert not np.allclose(ne, nl) and other.covered_fraction() > 0
        other.close()
        assert tuple(survey.highest_peak()) == pytest.approx((2.04, 0.96), abs=0.13)  # the 0.7 peak, on the grid
    finally:
        survey.close()


def test_survey_feed_sends_position_attitude_and_ground_speed():
    got = []

    class _Pose:
        time_s = 2.0
        position_ned = np.array([1.0, 2.0, -1.5])
        velocity_ned = np.array([0.3, 0.4, -0.1])
        q_wxyz = np.array([1.0, 0.0, 0.0, 0.0])

    class _Rec:
        surveying = True
        pose = _Pose()

    feed = SurveyFeed(lambda *a: got.append(a), 0.1)
    feed.on_tick(_Rec())
    ((pos, q, speed, t),) = got
    assert pos == (1.0, 2.0, -1.5) and q == (1.0, 0.0, 0.0, 0.0) and t == 2.0
    assert speed == pytest.approx(0.5)  # horizontal: hypot(0.3, 0.4)


def test_the_peak_yaw_target_is_rechosen_on_a_new_map(tmp_path):
    """The ``peak`` mode's target is live: a new map through ``drain`` moves it to that map's
    highest peak, and the yaw planner (nose from (0, 0)) turns from north-east-ish towards it."""
    from companion.follower.yaw import YawPlanner

    survey = Survey(FlightLog(tmp_path), CompanionConfig().planner, umap=_map(), start_xy=(0.0, 0.0))
    target = survey.highest_peak()
    assert tuple(target) == pytest.approx((2.04, 0.96), abs=0.13)
    yaw = YawPlanner("peak", max_rate_deg_s=1e6)
    assert yaw.update(0.1, None, (0.0, 0.0), target) == pytest.approx(math.atan2(0.96, 2.04), abs=0.06)
    second = GaussianMixture.from_std([1.0], [[-4.0, 0.0]], [[1.0, 1.0]], bounds=(-6.0, 6.0, -6.0, 6.0))

    class _Worker:
        def events(self):
            return [("map", second)]

        def close(self):
            pass

    survey.worker = _Worker()
    said = []
    survey.drain(3.0, lambda kind, msg: said.append(kind))
    assert said == ["map"] and survey.highest_peak() is target
    assert tuple(target) == pytest.approx((-4.0, 0.0), abs=0.13) and target.maps == 2
    assert abs(yaw.update(0.1, None, (0.0, 0.0), target)) == pytest.approx(math.pi, abs=1e-6)  # south
