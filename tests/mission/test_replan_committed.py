"""A new map replans from the committed path: the worker hands the planner the waypoints
already given to the follower (issue 12: a replan never starts from scratch)."""

import time

import numpy as np

from companion.mission.worker import SurveyWorker


class _Wp:
    def __init__(self, xy):
        self.xy = np.asarray(xy, dtype=float)
        self.state = "GLOBAL"


class LineSource:
    """Waypoints along north, 1 m apart; records each update_map call."""

    def __init__(self):
        self.k = 0
        self.updates = []

    @property
    def done(self):
        return False

    def next_waypoint(self):
        self.k += 1
        return _Wp((float(self.k), 0.0))

    def observe(self, xy):
        pass

    def update_map(self, new_map, committed=None):
        self.updates.append((new_map, None if committed is None else [tuple(c) for c in committed]))


class OneMapSource:
    """Reports one new map once it is armed."""

    def __init__(self):
        self.armed = False
        self.last_error = None

    def poll(self):
        if self.armed:
            self.armed = False
            return "map-2"
        return None


def _wait(cond, timeout=5.0):
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            raise AssertionError("timed out")
        time.sleep(0.005)


def test_update_map_gets_the_last_waypoints_handed_out():
    src, maps = LineSource(), OneMapSource()
    w = SurveyWorker(src, depth=4, map_source=maps, poll_period_s=0.01)
    w.start()
    try:
        taken = []
        for _ in range(5):
            _wait(lambda: len(w._buffer) > 0)
            taken.append(tuple(w.take().xy))
        maps.armed = True
        _wait(lambda: src.updates)
        new_map, committed = src.updates[0]
        assert new_map == "map-2"
        # the last three handed to the follower, oldest first - not the ones still buffered
        assert committed == taken[-3:]
    finally:
        w.close()


def test_no_waypoint_handed_yet_means_no_committed_path():
    src, maps = LineSource(), OneMapSource()
    maps.armed = True
    w = SurveyWorker(src, depth=1, map_source=maps, poll_period_s=0.01)
    w.start()
    try:
        _wait(lambda: src.updates)
        assert src.updates[0][1] is None
    finally:
        w.close()
