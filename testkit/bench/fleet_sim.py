"""A planner-level fleet simulation (issue 18): N members fly their plans as kinematic points.

Not a flight model: each member flies the polyline of its waypoints at ``v`` m/s (the plan's
own path at ``v_des``, no follower, no B-spline), its sensor observing every ``dt``; the
members talk through a ``companion.fleet.bus.MemoryHub`` (seeded loss, duplicates,
reordering, partitions) with the real ``FleetNode`` / ``FleetWaypoints`` / ``FleetPolicy`` /
auction; time is simulated (``FleetNode.step(t)``). ``kill`` stops a member (no more messages,
no more flight) at a time; ``partition`` splits the hub between two times. The fleet's score
is the surveillance score (``CoverageRaster``) of the union of the flown paths, sampled every
``score_every_s``; separations are sampled every step. ``homes``: each member's own local
origin in the shared frame (``FleetConfig.home_ned``, north and east): its map is the shared
one moved into its frame, it plans and observes there, its messages go through the shared
frame; paths, separations and scores are in the shared frame. ``ahead``: waypoints each member
has given out beyond the one it flies to (0: it flies each one as it is planned; a flight's
follower holds about three legs and the survey's worker ``planner_buffer`` more, so a waypoint
there is flown several seconds after it was planned, the others' plans moving meanwhile).
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from companion.config import PlannerConfig
from companion.evaluation.metrics import CoverageRaster
from companion.fleet.bus import MemoryHub
from companion.fleet.frames import to_member_frame
from companion.fleet.node import FleetNode
from companion.fleet.separation import altitude_for
from companion.fleet.settings import FleetConfig
from companion.fleet.source import FleetWaypoints
from companion.planner.waypoints import WaypointGenerator

__all__ = ["SimResult", "simulate", "spread_starts", "spread_launch", "local_map"]


@dataclasses.dataclass
class SimResult:
    times: np.ndarray  # score sample times (s)
    scores: np.ndarray  # fleet score at those times
    paths: dict  # vehicle id -> (times (k,), xy (k, 2))
    min_horizontal_m: float
    min_3d_m: float
    bytes_per_s: dict  # vehicle id -> published bytes per second of its flight
    nodes: dict  # vehicle id -> FleetNode (None for a plain planner)
    sources: dict
    hub: MemoryHub | None

    def time_to(self, score: float) -> float | None:
        k = np.nonzero(self.scores >= score - 1e-12)[0]
        return None if k.size == 0 else float(self.times[k[0]])


def spread_starts(start, n: int, bounds, spacing: float = 3.0) -> np.ndarray:
    """``n`` starts ``spacing`` m apart on an east-west line through ``start``, in ``bounds``."""
    s = np.asarray(start, dtype=float).reshape(2)
    offs = (np.arange(n) - (n - 1) / 2.0) * spacing
    pts = np.stack([np.full(n, s[0]), s[1] + offs], -1)
    b = bounds
    pts[:, 1] += max(0.0, b[2] - pts[:, 1].min()) - max(0.0, pts[:, 1].max() - b[3])
    pts[:, 0] = np.clip(pts[:, 0], b[0], b[1])
    return pts


def local_map(umap, home):
    """The map ``umap`` (shared frame) in the frame whose origin is at ``home`` (2,)."""
    return to_member_frame(umap, home)


def spread_launch(start, n: int, bounds) -> np.ndarray:
    """A spread launch: member ``j`` (0..n-1) at ``start`` turned by ``2 pi j / n`` round the
    centre of ``bounds`` (member 0 at ``start``; all as far from the centre), clipped to them."""
    b = bounds
    c = np.array([0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])])
    d = np.asarray(start, dtype=float).reshape(2) - c
    a = 2.0 * math.pi * np.arange(n) / n
    pts = c + np.stack([d[0] * np.cos(a) - d[1] * np.sin(a), d[0] * np.sin(a) + d[1] * np.cos(a)], -1)
    return np.stack([np.clip(pts[:, 0], b[0], b[1]), np.clip(pts[:, 1], b[2], b[3])], -1)


class _Flyer:
    def __init__(self, vid, source, node, start, altitude, home=(0.0, 0.0), ahead: int = 0):
        self.vid, self.source, self.node = vid, source, node
        self.ahead, self.queue = int(ahead), collections.deque()
        self.home = np.asarray(home, dtype=float).reshape(2)
        self.pos = np.asarray(start, dtype=float).copy()
        self.altitude = altitude
        self.target = None
        self.alive = True
        self.t_path = [0.0]
        self.path = [self.pos.copy()]
        self.idle = 0

    def _next(self):
        while len(self.queue) <= self.ahead and not self.source.done:
            self.queue.append(np.asarray(self.source.next_waypoint().xy, dtype=float).reshape(2) + self.home)
        return self.queue.popleft() if self.queue else None

    def fly(self, t: float, dist: float) -> None:
        for _ in range(64):
            if self.target is None:
                self.target = self._next()
                if self.target is None:
                    return
            d = math.hypot(*(self.target - self.pos))
            if d > dist:
                self.pos = self.pos + (self.target - self.pos) * (dist / d)
                break
            self.pos, dist = self.target.copy(), dist - d
            self.target = None
            self.idle = self.idle + 1 if d == 0.0 else 0
            if self.idle > 32:  # the planner repeats its last waypoint: wait here this step
                self.idle = 0
                break
        self.t_path.append(t)
        self.path.append(self.pos.copy())
        self.source.observe(self.pos - self.home)  # a fleet member's source tells its node too


def simulate(umap, starts, *, fleet: bool = True, v: float = 0.7, dt: float = 0.1, t_end: float = 120.0,
             radius: float = 1.0, hub: MemoryHub | None = None, fleet_config: FleetConfig | None = None,
             planner_config: PlannerConfig | None = None, kill: dict | None = None, partition=None,
             score_every_s: float = 1.0, stop_at_score: float | None = None, base_altitude_m: float = 1.0,
             on_step=None, homes=None, ahead: int = 0) -> SimResult:
    """Fly ``len(starts)`` members (see module docstring); ``fleet=False``: plain coverage
    planners that do not talk (``starts`` of one: the single vehicle). ``partition``:
    ``(t_from, t_to, groups)`` with groups of vehicle ids. ``on_step(t, {id: (node, source,
    alive)})`` is called after every step (tests probe the members there)."""
    pcfg = planner_config or dataclasses.replace(PlannerConfig(), mode="coverage", sensor_radius_m=radius)
    fcfg = fleet_config or FleetConfig(vehicle_id=1)
    hub = hub if hub is not None or not fleet else MemoryHub()
    flyers: list[_Flyer] = []
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    homes = np.zeros_like(starts) if homes is None else np.asarray(homes, dtype=float).reshape(-1, 2)
    for k, (s, h) in enumerate(zip(starts, homes)):
        vid = k + 1
        alt = altitude_for(vid, base_altitude_m, fcfg.altitude_layer_m)
        mine = umap if not np.any(h) else local_map(umap, h)
        if fleet:
            cfg = dataclasses.replace(fcfg, vehicle_id=vid, home_ned=(float(h[0]), float(h[1]), 0.0))
            node = FleetNode(cfg, hub.connect(str(vid)), mine, altitude_m=alt)
            node.observe(s - h, 0.0)
            src = FleetWaypoints(node, mine, pcfg, s - h, claim_radius_m=cfg.claim_radius_m,
                                 min_separation_m=cfg.min_separation_m,
                                 separation_buffer_m=cfg.separation_buffer_m)
        else:
            node, src = None, WaypointGenerator(mine, pcfg, start=tuple(s - h))
        flyers.append(_Flyer(vid, src, node, s, alt, h, ahead))
    raster = CoverageRaster(umap, radius)
    kill = dict(kill or {})
    times, scores = [0.0], [0.0]
    stamped = {f.vid: 0 for f in flyers}
    min_h = min_3d = math.inf
    t, next_score, parted = 0.0, score_every_s, False
    steps = int(round(t_end / dt))
    for i in range(1, steps + 1):
        t = i * dt
        if partition is not None and hub is not None:
            if not parted and partition[0] <= t < partition[1]:
                hub.partition(*partition[2])
                parted = True
            elif parted and t >= partition[1]:
                hub.heal()
                parted = False
        for f in flyers:
            if f.alive and f.vid in kill and t >= kill[f.vid]:
                f.alive = False
                if f.node is not None:
                    f.node.bus.close()
            if f.alive:
                if f.node is not None:
                    f.node.step(t)
                f.fly(t, v * dt)
        live = [f for f in flyers if f.alive]
        if on_step is not None:
            on_step(t, {f.vid: (f.node, f.source, f.alive) for f in flyers})
        for a in range(len(live)):
            for b in range(a + 1, len(live)):
                dh = math.hypot(*(live[a].pos - live[b].pos))
                min_h = min(min_h, dh)
                min_3d = min(min_3d, math.hypot(dh, live[a].altitude - live[b].altitude))
        if t >= next_score - 1e-9 or i == steps:
            next_score += score_every_s
            for f in flyers:
                k0 = max(stamped[f.vid] - 1, 0)
                if len(f.path) - k0 >= 2:
                    raster.stamp_path(np.array(f.path[k0:]))
                stamped[f.vid] = len(f.path)
            times.append(t)
            scores.append(raster.covered_fraction())
            if stop_at_score is not None and scores[-1] >= stop_at_score:
                break
            if all(not f.alive or (f.target is None and not f.queue and f.source.done) for f in flyers):
                break
    paths = {f.vid: (np.array(f.t_path), np.array(f.path)) for f in flyers}
    bps = {f.vid: (f.node.bus.sent_bytes / max(f.t_path[-1], 1e-9)) if f.node is not None else 0.0 for f in flyers}
    return SimResult(np.array(times), np.array(scores), paths, min_h, min_3d, bps,
                     {f.vid: f.node for f in flyers}, {f.vid: f.source for f in flyers}, hub)
