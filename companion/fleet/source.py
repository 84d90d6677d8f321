"""``FleetWaypoints``: the survey's waypoint source for a fleet member (issue 18).

A ``WaypointGenerator`` in coverage mode with the ``FleetPolicy`` (the auction decides where
it stops), fed with the others' footprint segments (``FleetNode.take_segments``: into the
generator's coverage field, visible at its next restart like its own), its waypoints moved out
of the others' way (``separation.deconflict``) and announced to them (``FleetNode.set_plan``).
When the generator has finished and the auction changed since (a member lost or joined, a
task freed), it replans on the same map from its last waypoint.

It announces its committed path (``FleetNode.set_plan``): *every* waypoint it has given out
that is not yet flown, from the leg the flown position is on (the nearest of the first legs
ahead; a flight's follower holds about three legs and the survey's worker computes
``planner_buffer`` more ahead, so a waypoint is flown several seconds after it was planned, and
a committed path of the newest few only left the turns in between unseen); each new waypoint's
leg keeps the clearance from every other member's committed path, not only its points. All calls come
from one thread (the survey worker, or the bench's loop).
"""

from __future__ import annotations

import collections
import dataclasses

import numpy as np

from companion.fleet.node import next_map_version
from companion.fleet.policy import FleetPolicy
from companion.fleet.separation import deconflict_step, segment_distances
from companion.planner.waypoints import WaypointGenerator

__all__ = ["FleetWaypoints", "PLAN_AHEAD"]

PLAN_AHEAD = 12  # waypoints of the committed path on the wire (a flight has about 8 given out and not flown)


class FleetWaypoints:
    """The fleet member's waypoints (module docstring); ``node`` a ``FleetNode``."""

    def __init__(self, node, umap, planner_config, start, *, claim_radius_m: float, min_separation_m: float,
                 separation_buffer_m: float = 0.5) -> None:
        self.node = node
        self.min_separation_m = float(min_separation_m)
        self.buffer_m = float(separation_buffer_m)
        self.policy = FleetPolicy(node, claim_radius_m)
        self.gen = WaypointGenerator(umap, planner_config, start=tuple(np.asarray(start, dtype=float)[:2]),
                                     policy=self.policy)
        node.bind_coverage(lambda pts: self.gen.field.evaluate(pts))
        self._recent: collections.deque = collections.deque(maxlen=32)  # given out, not yet flown
        self._resumed_at = node.assignment_version
        self._hold = None  # the start, repeated until the node has settled its first auction and it is its turn
        self._seen_at = None  # the node's time at the first flown position (the survey's start)
        self._turn = False
        self._observed = False
        self.merged = 0
        self.moved = 0

    def _merge(self) -> None:
        for p, q in self.node.take_segments():
            self.gen.field.add_segment(p, q)
            self.merged += 1

    @property
    def done(self) -> bool:
        self._merge()
        if self.gen.done and self.node.assignment_version != self._resumed_at:
            self._resumed_at = self.node.assignment_version
            self.gen.update_map(self.gen.umap, committed=[tuple(self.gen.last_xy)])
        done = self.gen.done
        self._announce(done)
        return done

    def _announce(self, done: bool) -> None:
        """The committed path to the node: the waypoints given out and not flown, from the end of
        the leg the flown position is on (the nearest of the first 8 legs; the earlier one on a
        tie; the peers join the position to it); the legs before it are dropped for good."""
        pos = self.node.position_xy
        ahead = list(self._recent)
        if len(ahead) >= 2 and pos is not None:
            w = ahead[:9]
            d = np.array([float(segment_distances(a, b, pos)[0]) for a, b in zip(w[:-1], w[1:])])
            for _ in range(int(np.argmin(d))):
                self._recent.popleft()  # the start of the leg flown stays first (the next trim's leg)
            ahead = list(self._recent)[1:]
        self.node.set_plan(ahead[:PLAN_AHEAD], done=done)

    def _ready(self) -> bool:
        """It may move: the first auction settled, and its turn after the members of lower ids
        since its survey began (``FleetNode.my_turn``)."""
        if not self._turn and self._observed:
            if self._seen_at is None:
                self._seen_at = self.node.now_s
            self._turn = self._seen_at is not None and self.node.my_turn(self._seen_at)
        return self._turn

    def _seen(self) -> None:
        self._observed = True
        if self._seen_at is None:
            self._seen_at = self.node.now_s

    def next_waypoint(self):
        self._merge()
        if self._hold is not None or not self._ready():
            if not self._ready():
                if self._hold is None:
                    self._hold = self.gen.next_waypoint()  # the start
                    self.node.set_plan([self._hold.xy])
                return self._hold
            self._hold = None
        wp = self.gen.next_waypoint()
        here = self.node.position_xy  # the first leg (after the hold) is from where it is
        prev = self._recent[-1] if self._recent else (wp.xy if here is None else here)
        xy = deconflict_step(prev, wp.xy, self.node.others_points(), self.min_separation_m + self.buffer_m,
                             self.gen.umap.bounds, paths=self.node.others_segments())
        if not np.array_equal(xy, wp.xy):
            self.moved += 1
            xy.setflags(write=False)
            wp = dataclasses.replace(wp, xy=xy)
        self._recent.append(np.asarray(wp.xy, dtype=float))
        self._announce(self.gen.done)
        return wp

    def observe(self, position_xy) -> None:
        """The flown position: to the planner's coverage and to the fleet (own segments)."""
        self._merge()
        self._seen()
        self.gen.observe(position_xy)
        self.node.observe(position_xy)

    def observe_pose(self, position_ned, attitude, speed: float = 0.0) -> None:
        """Issue 15: the pose flown, for a sensor whose footprint depends on it: the planner
        sweeps that footprint, the fleet hears of the position (its segments are positions)."""
        self._merge()
        self._seen()
        self.gen.observe_pose(position_ned, attitude, speed)
        self.node.observe((float(position_ned[0]), float(position_ned[1])))

    def update_map(self, new_map, committed=None) -> None:
        self._merge()
        self.gen.update_map(new_map, committed=committed)
        self.node.set_map(new_map, next_map_version(new_map, self.node.map_version))
