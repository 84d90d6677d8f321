"""``Survey``: the one owner of the map, the planner and the coverage (the map's one route in).

Built from what the flight will look at (an uncertainty map, or a fixed waypoint list), it
makes the waypoint source in ``prepare()`` — before arming, so a planner that cannot be built
or cannot produce its first waypoint stops the mission on the ground — and runs it in a
``SurveyWorker`` thread. Every map the flight uses enters here: the first one at
construction, new ones from the map source (polled in the worker) through ``drain()``; each
goes to the planner, the coverage score and the flight log (``FlightLog.map_used``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from companion.config import PlannerConfig
from companion.evaluation.metrics import CoverageRaster
from companion.follower.yaw import PeakTarget
from companion.logs.flightlog import FlightLog
from companion.mission.waypoints import FixedWaypoints, WaypointSource
from companion.mission.worker import SurveyWorker
from companion.sensor import PoseSensor, as_footprint, rpy_from_quaternion

__all__ = ["Survey"]


class Survey:
    """What is surveyed and how (see module docstring).

    ``umap``: the uncertainty map (None for a fixed-waypoint flight); ``waypoints``: a fixed
    (north, east) list instead of the planner; ``map_source``: new maps in flight (``poll()``
    and ``last_error``); ``estimator``: the map source that also wants the flown positions
    (``observe(xy, t)``, ``observe_pose``), declared, or None; ``target_score``: > 0 keeps a
    coverage raster. ``sensor`` (issue 15): the sensor model (``companion.sensor``; default the
    disc of ``planner.sensor_radius_m``) the planner plans with and the coverage and the
    estimator observe with, from the pose flown (``observe_pose``: attitude from the vehicle).
    ``separation``: in a fleet (issue 18), the ``SeparationSource`` the envelope checks, or None;
    ``airspace``: the fleet's take-off, transit and landing rules (``mission.airspace.Airspace``), or None.
    """

    def __init__(self, log: FlightLog, planner: PlannerConfig, *, umap=None, waypoints=None,
                 start_xy=None, map_source=None, estimator=None, target_score: float = 0.0,
                 buffer: int = 2, poll_period_s: float = 0.5,
                 make_source: Callable[[np.ndarray], WaypointSource] | None = None,
                 pending_map=None, separation=None, sensor=None, altitude_plan=None, airspace=None) -> None:
        if umap is None and waypoints is None and make_source is None and pending_map is None:
            raise ValueError("a survey needs a map or a waypoint list")
        self.log = log
        self.planner_config = planner
        self.umap = umap
        self.fixed = None if waypoints is None else np.asarray(waypoints, dtype=float)
        self.start_xy = None if start_xy is None else np.asarray(start_xy, dtype=float)
        self.map_source = map_source
        self.estimator = estimator
        self.target_score = float(target_score)
        self.buffer = int(buffer)
        self.poll_period_s = float(poll_period_s)
        self._make_source = make_source
        self.separation = separation
        self.airspace = airspace  # issue 18: the fleet's rules outside the survey (mission.airspace.Airspace), or None
        self.sensor = as_footprint(planner.sensor_radius_m if sensor is None else sensor)
        self.altitude_plan = altitude_plan  # issue 15: per-peak altitudes (planner.altitude_plan), or None
        self.worker: SurveyWorker | None = None
        self.start: np.ndarray | None = None
        self.coverage = None
        self._last_xy: tuple[float, float] | None = None
        self._peak: PeakTarget | None = None
        #: a georeferenced map placed from the vehicle's home in the connect phase (``place_map``)
        self.pending_map = pending_map
        if umap is not None:
            self.place_map(umap)

    def place_map(self, umap) -> None:
        """The first map (at construction, or placed in the connect phase before ``prepare``)."""
        self.umap = umap
        self.pending_map = None
        self.log.map_used(0.0, umap)
        if self.target_score > 0:
            self.coverage = CoverageRaster(umap, self.sensor)

    def prepare(self, here_xy) -> None:
        """Build the waypoint source at the start (``start_xy``, else ``here_xy``), compute its
        first waypoint, start the worker. Raises what the planner raises (on the ground)."""
        start = self.start_xy if self.start_xy is not None else np.asarray(here_xy, dtype=float)[:2]
        self.start = np.array(start, dtype=float)
        if self._make_source is not None:
            source = self._make_source(self.start)
        elif self.fixed is not None:
            source = FixedWaypoints(self.fixed)
        else:
            from companion.planner.waypoints import WaypointGenerator

            source = WaypointGenerator(self.umap, self.planner_config, start=tuple(self.start), footprint=self.sensor,
                                       altitude_plan=self.altitude_plan)
        first = None if source.done else source.next_waypoint()
        if first is not None and not np.all(np.isfinite(np.asarray(first.xy, dtype=float))):
            raise ValueError(f"the planner's first waypoint is not finite: {first.xy}")
        self.worker = SurveyWorker(source, depth=self.buffer, map_source=self.map_source,
                                   estimator=self.estimator, poll_period_s=self.poll_period_s,
                                   first=first)
        self.worker.start()  # fills its buffer while the vehicle takes off

    def take(self):
        return self.worker.take()

    def exhausted(self) -> bool:
        return self.worker.exhausted()

    @property
    def error(self) -> BaseException | None:
        return None if self.worker is None else self.worker.error

    def observe(self, xy: tuple[float, float], t: float) -> None:
        """The flown position: to the planner and the estimator (worker), and the score."""
        self.worker.observe(xy, t)
        if self.coverage is not None:
            self.coverage.stamp_path(np.array([self._last_xy or xy, xy]))
            self._last_xy = xy

    def observe_pose(self, position_ned, q_wxyz, speed: float, t: float) -> None:
        """Issue 15: the pose flown (NED m, attitude ``[w, x, y, z]`` from the vehicle, ground
        speed m/s) to the planner and the estimator (worker), and the score, each seeing the
        sensor's footprint of that pose (a pose-independent disc: ``observe`` of the position)."""
        pos = np.asarray(position_ned, dtype=float)
        if not isinstance(self.sensor, PoseSensor):  # the disc sees the same from any pose
            self.observe((float(pos[0]), float(pos[1])), t)
            return
        self.worker.observe_pose(position_ned, q_wxyz, speed, t)
        if self.coverage is not None and pos[2] < 0:
            self.coverage.stamp_poses(pos[None, :2], -pos[2], rpy_from_quaternion(q_wxyz)[None, :], speed)

    def highest_peak(self) -> PeakTarget | None:
        """The ``peak`` yaw mode's target: the (north, east) of the map's highest value on a
        101 x 101 grid over its bounds, as a live ``PeakTarget`` re-chosen on every new map
        (``drain``); None without a map."""
        if self.umap is None:
            return None
        if self._peak is None:
            self._peak = PeakTarget(self.umap)
        return self._peak

    def covered_fraction(self) -> float:
        return 0.0 if self.coverage is None else self.coverage.covered_fraction()

    def drain(self, vehicle_time_s: float, say_event: Callable[[str, str], None]) -> None:
        """Take in what the worker found (new maps, refused maps); call it off the tick."""
        if self.worker is None:
            return
        for kind, item in self.worker.events():
            if kind == "map_error":
                say_event("map", item)
                continue
            self.umap = item
            if self._peak is not None:  # the peak yaw mode points at the new map's highest peak
                self._peak.choose(item)
            if self.coverage is not None:  # a new map starts a new union (eq. 1.2)
                self.coverage = CoverageRaster(item, self.sensor)
            self.log.map_used(vehicle_time_s, item)
            say_event("map", "new map received")

    def close(self) -> None:
        if self.worker is not None:
            self.worker.close()
