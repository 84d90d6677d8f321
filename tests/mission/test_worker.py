"""The survey's worker thread: the planner and the map source never hold up the control tick."""

from __future__ import annotations

import asyncio
import threading
import time
from dataclasses import dataclass

import numpy as np

from companion.config import CompanionConfig
from companion.follower import Follower
from companion.logs.flightlog import FlightLog
from companion.mavlink_io.pose import Pose
from companion.mission import ControlTick, FixedWaypoints
from companion.mission.observers import TickLog, WaypointFeed
from companion.mission.worker import SurveyWorker

CONFIG = CompanionConfig()
POSE_PERIOD_S = 0.02


@dataclass
class _Wp:
    xy: np.ndarray
    state: str = "GLOBAL"
    altitude_m: float | None = None


class SlowSource:
    """A waypoint source that takes ``delay_s`` of wall time per waypoint (a slow planner)."""

    def __init__(self, n: int, delay_s: float) -> None:
        self.n, self.delay_s, self.k = n, delay_s, 0
        self.observed: list = []
        self.maps: list = []
        self.threads: set[str] = set()

    @property
    def done(self) -> bool:
        return self.k >= self.n

    def next_waypoint(self):
        self.threads.add(threading.current_thread().name)
        time.sleep(self.delay_s)
        self.k += 1
        return _Wp(np.array([float(self.k), 0.0]))

    def observe(self, xy) -> None:
        self.threads.add(threading.current_thread().name)
        self.observed.append(xy)

    def update_map(self, m, committed=None) -> None:
        self.maps.append(m)


class PoseVehicle:
    """Poses at 50 Hz of wall time; records the wall time of every setpoint."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.pose = None
        self.armed, self.landed_state = True, "IN_AIR"
        self.sent_wall: list[float] = []

    async def poses(self):
        q = np.array([1.0, 0.0, 0.0, 0.0])
        for k in range(self.n):
            await asyncio.sleep(POSE_PERIOD_S)
            t = 10.0 + k * POSE_PERIOD_S
            self.pose = Pose(t, np.array([0.0, 0.0, -1.0]), np.zeros(3), q, time.monotonic(), 0.0)
            yield self.pose

    def send_attitude_target(self, q, thrust, time_s=None):
        self.sent_wall.append(time.monotonic())
        return True


def test_a_slow_planner_never_delays_a_setpoint(tmp_path):
    source = SlowSource(n=20, delay_s=0.5)
    worker = SurveyWorker(source, depth=2)
    worker.start()
    vehicle = PoseVehicle(n=100)  # 2 s of poses
    tick = ControlTick(vehicle, converged_m=0.3,
                       on_breach=lambda b: None, say_event=lambda k, m: None)
    follower = Follower(CONFIG.follower, mass_kg=1.0, hover_thrust=0.49)
    follower.append_waypoint((0.0, 0.0, -1.0))
    tick.follower = follower
    late = []
    appended = []

    def append(xy, state, altitude_m=None):
        appended.append(xy)
        follower.append_waypoint((float(xy[0]), float(xy[1]), -1.0))

    log = FlightLog(tmp_path)
    tick.observers += [TickLog(log, lambda: "NONE"),
                       WaypointFeed(follower, worker.take, worker.exhausted, append,
                                    lambda: late.append(1))]
    tick.start_streaming()
    tick.surveying = True
    try:
        asyncio.run(tick.run())
    finally:
        worker.close()
    assert tick.error is None
    assert len(vehicle.sent_wall) == 100  # one setpoint per pose
    gaps = np.diff(vehicle.sent_wall)
    assert gaps.max() < 3 * POSE_PERIOD_S + 0.05, gaps.max()  # never a planner-sized gap (0.5 s)
    assert 2 <= len(appended) <= 5  # the planner's waypoints still arrive as they are made
    assert late  # the empty buffer was reported
    cols = log.columns()
    assert np.all(np.diff(cols["sent_wall_s"]) > 0)  # the wall-clock send time of every tick
    assert source.threads == {"survey-worker"}  # every planner call off the event loop


class SlowMapSource:
    def __init__(self) -> None:
        self.polls = 0
        self.last_error = None

    def poll(self):
        self.polls += 1
        time.sleep(0.3)  # a slow file read
        return {"map": self.polls} if self.polls == 2 else None


def test_map_polls_run_in_the_worker_and_reach_the_planner_there():
    source = SlowSource(n=3, delay_s=0.0)
    maps = SlowMapSource()
    worker = SurveyWorker(source, depth=2, map_source=maps, poll_period_s=0.05)
    worker.start()
    t0 = time.monotonic()
    got = []
    while time.monotonic() - t0 < 2.0 and not got:
        got = [e for e in worker.events() if e[0] == "map"]
        time.sleep(0.01)
    worker.observe((1.0, 2.0), 5.0)
    time.sleep(0.7)  # at most one slow poll (0.3 s) in between
    worker.close()
    assert got == [("map", {"map": 2})]
    assert source.maps == [{"map": 2}]
    assert source.observed == [(1.0, 2.0)]
    assert source.threads == {"survey-worker"}


def test_fixed_waypoints_run_out_and_the_worker_says_so():
    worker = SurveyWorker(FixedWaypoints([[0.0, 0.0], [1.0, 1.0]]), depth=4)
    worker.start()
    time.sleep(0.2)
    out = [worker.take(), worker.take()]
    worker.close()
    assert [tuple(w.xy) for w in out] == [(0.0, 0.0), (1.0, 1.0)]
    assert worker.take() is None and worker.exhausted()


def test_a_planner_error_is_kept_for_the_mission_not_raised():
    class Broken(SlowSource):
        def next_waypoint(self):
            raise FloatingPointError("boom")

    worker = SurveyWorker(Broken(3, 0.0), depth=2)
    worker.start()
    time.sleep(0.2)
    worker.close()
    assert isinstance(worker.error, FloatingPointError) and worker.exhausted()
