"""``FleetNode``: one vehicle's member of the fleet (issue 18).

Driven by ``step(now_s)`` (a clock of the caller's: vehicle or monotonic seconds; the bench's
simulated time), it reads the bus, refuses malformed messages at the edge (counted), keeps
the peers' last state (position, plan, bundle, acks; when last heard), notices members lost
(nothing for ``loss_timeout_s``) and joined, merges the others' segments through
``FleetCoverage`` into a queue the planner takes (``take_segments``), runs a round of the
bundle auction, and publishes once per ``1 / publish_rate_hz``. Thread-safe: ``observe``
(the survey), ``take_segments`` and the snapshots (the planner's thread), ``nearest`` (the
control tick) and ``step`` (the fleet's own thread) may come from different threads.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass, field

import numpy as np

from companion.fleet.allocation import BundleAuction, disc_samples, task_worth
from companion.fleet.bus import FleetBus
from companion.fleet.ledger import FleetCoverage
from companion.fleet.messages import FLAG_DONE, FLAG_GROUNDED, MAX_PLAN, FleetMessage, FleetMessageError, decode, encode
from companion.fleet.settings import FleetConfig
from companion.maps.grid import GridMap
from companion.maps.mixture import GaussianMixture
from companion.planner.peaks import local_maxima

__all__ = ["FleetNode", "Peer", "fleet_tasks", "next_map_version"]


def next_map_version(umap, current: int) -> int:
    """The fleet's version of a new map ``umap`` taken at version ``current``: the publisher's
    number when the file carried one above ``current`` (every member reloading the one
    estimator's file then agrees, even one that missed a publication), else ``current + 1``."""
    v = umap.version if isinstance(umap, (GridMap, GaussianMixture)) else None
    return int(v) if v is not None and v > current else current + 1


def fleet_tasks(umap, radius: float, regions: bool) -> np.ndarray:
    """The auction's tasks (n, 2), the same on every member with the same map: the map's peaks
    (``planner.peaks.local_maxima``), highest first, then, with ``regions``, the points of a grid
    ``1.5 radius`` apart whose value is at least 1 % of the highest peak's and that are more
    than ``1.5 radius`` from every task before them (the flanks of wide peaks: more than one
    member can work on one wide peak, each on its own disc)."""
    pts, vals = local_maxima(umap)
    tasks = [np.asarray(p, dtype=float) for p in np.asarray(pts, dtype=float).reshape(-1, 2)]
    if regions and len(vals):
        b = umap.bounds
        step = 1.5 * radius
        n = np.arange(b[0] + 0.5 * step, b[1], step)
        e = np.arange(b[2] + 0.5 * step, b[3], step)
        grid = np.stack(np.meshgrid(n, e, indexing="ij"), -1).reshape(-1, 2)
        gv = np.asarray(umap.value(grid), dtype=float)
        for k in np.argsort(-gv, kind="stable"):
            if gv[k] < 0.01 * float(vals[0]) or len(tasks) >= 64:
                break
            if all(np.hypot(*(grid[k] - t)) > step for t in tasks):
                tasks.append(grid[k])
    return np.asarray(tasks, dtype=float).reshape(-1, 2)


@dataclass
class Peer:
    """What this member knows of another one."""

    vehicle_id: int
    last_heard_s: float
    position_ned: tuple[float, float, float]
    plan: np.ndarray
    claims: tuple[tuple[int, float], ...]
    ack_of_me: int = 0
    ack_since_s: float = 0.0
    flags: int = 0
    live: bool = True
    map_version: int = 0
    seqs: set = field(default_factory=set)
    velocity: tuple[float, float] = (0.0, 0.0)  # from its last two positions (its own clock)
    sent_s: float | None = None  # the time in its newest message
    # its announced waypoint changed (a held member repeats its start; one flying a waypoint at a
    # time, nothing buffered, announces one point and moves it on: it is moving)
    plan_moved: bool = False


class FleetNode:
    """One member (module docstring). ``umap``: the map (its peaks are the tasks);
    ``altitude_m``: this member's layer altitude (positive up)."""

    def __init__(self, cfg: FleetConfig, bus: FleetBus, umap, *, altitude_m: float = 1.0, map_version: int = 0) -> None:
        if cfg.vehicle_id < 1:
            raise ValueError("fleet.vehicle_id: a fleet member needs an id >= 1")
        self.cfg = cfg
        self.vehicle_id = cfg.vehicle_id
        self.bus = bus
        self.altitude_m = float(altitude_m)
        self.min_separation_m = cfg.min_separation_m
        self.home = np.asarray(cfg.home_ned, dtype=float).reshape(3)  # this member's origin, shared frame
        self.vertical_separation_m = cfg.vertical_separation_m
        self._lock = threading.RLock()
        self._incoming: list[tuple[np.ndarray, np.ndarray]] = []
        self.coverage = FleetCoverage(self.vehicle_id, self._queue_segment, bounds=umap.bounds,
                                      map_version=map_version)
        self.peers: dict[int, Peer] = {}
        self.events: list[tuple[float, str, int]] = []  # (time, "joined" | "lost", vehicle id)
        self.refused = 0
        self.received = 0
        self.seq = 0
        self.position_xy: np.ndarray | None = None
        self.located: tuple[np.ndarray, int, np.ndarray | None] | None = None  # ``locate``: the vehicle's own
        self.plan: np.ndarray = np.zeros((0, 2))
        self.done = False
        self._sent_upto = 0
        self._first_step_s: float | None = None
        self.settled_at: float | None = None  # when it settled (its clock)
        self._now_s: float | None = None
        self._next_publish = -math.inf
        self._coverage_at = None  # points (..., 2) -> c, the planner's fleet coverage field
        self.set_map(umap, map_version)

    # -- wiring ----------------------------------------------------------------------------
    def set_map(self, umap, version: int) -> None:
        """A new map (version): its peaks are the new tasks; the auction starts afresh."""
        with self._lock:
            self.umap = umap
            self.map_version = int(version)
            self.coverage.set_map_version(version)
            self.tasks = fleet_tasks(umap, self.cfg.claim_radius_m, self.cfg.region_tasks)
            self._samples = disc_samples(self.tasks, self.cfg.claim_radius_m)
            self._base = np.asarray(umap.value(self._samples), dtype=float) if len(self.tasks) else np.zeros((0, 1))
            self.auction = BundleAuction(self.vehicle_id, self.tasks, bundle_size=self.cfg.bundle_size,
                                         transit_horizon_m=self.cfg.transit_horizon_m)
            self.assignment_version = 0

    def bind_coverage(self, coverage_at) -> None:
        """``coverage_at(points (..., 2)) -> c``: the fleet's coverage as the planner sees it."""
        self._coverage_at = coverage_at

    # -- the survey's side -------------------------------------------------------------------
    def observe(self, xy, t: float | None = None) -> None:
        """The own sensor was at ``xy`` (north, east)."""
        p = np.asarray(xy, dtype=float).reshape(2)
        if not np.all(np.isfinite(p)):
            return
        with self._lock:
            self.position_xy = p
            self.coverage.observe_own(p)

    def set_plan(self, waypoints, done: bool = False) -> None:
        """The committed path: the waypoints the follower is about to fly, nearest first (at most
        ``messages.MAX_PLAN``)."""
        with self._lock:
            self.plan = np.asarray(waypoints, dtype=float).reshape(-1, 2)[:MAX_PLAN]
            self.done = bool(done)

    def locate(self, position_ned, flags: int = 0, plan=None) -> None:
        """The vehicle's own position (local NED, altitude included), its stage flags
        (``airspace.STAGES``) and, outside the survey, its committed path (None: ``set_plan``'s):
        what the wire carries from now on (``airspace.FleetAirspace``; the survey's ``observe``
        still feeds the coverage and the auction). Called from the control tick: one attribute
        set at once, no lock (the fleet's thread may hold it for a whole step)."""
        self.located = (np.asarray(position_ned, dtype=float).reshape(3).copy(), int(flags),
                        None if plan is None else np.asarray(plan, dtype=float).reshape(-1, 2)[:MAX_PLAN])

    def _queue_segment(self, p, q) -> None:
        self._incoming.append((np.array(p, dtype=float), np.array(q, dtype=float)))

    def take_segments(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The others' segments merged since the last call (each once)."""
        with self._lock:
            out, self._incoming = self._incoming, []
        return out

    # -- snapshots ---------------------------------------------------------------------------
    def live_peers(self) -> list[Peer]:
        with self._lock:
            return [p for p in self.peers.values() if p.live]

    def others_claims(self) -> dict[int, tuple[tuple[int, float], ...]]:
        return {p.vehicle_id: p.claims for p in self.live_peers()}

    def blocked_tasks(self) -> set[int]:
        """Tasks another live member wins now."""
        with self._lock:
            w = self.auction.winners(self.others_claims())
        return {t for t, v in w.items() if v != self.vehicle_id}

    @property
    def settled(self) -> bool:
        """The first auction has had ``start_settle_s`` of the fleet's messages (the member may
        move: its first target is decided with the others' bundles); once settled, for good."""
        with self._lock:
            if self.settled_at is None and self._now_s is not None \
                    and self._now_s - self._first_step_s >= self.cfg.start_settle_s:
                self.settled_at = self._now_s
            return self.settled_at is not None

    def my_turn(self, since_s: float) -> bool:
        """Settled, ``1.5`` publish periods per live member of a lower id passed since ``since_s``
        or the settling, whichever is later, and every live member of a lower id seen moving (a
        committed path of two or more points, or done) or ``loss_timeout_s`` passed (our choice,
        issue 18: the first waypoints a member gives out come at once, a flight's buffer
        filling, so members that start together plan them one after another by id, each having
        heard the ones before, even when a higher id began its survey first). A member that gives
        out one waypoint at a time is seen moving when its announced waypoint changes."""
        with self._lock:
            if not self.settled:
                return False
            t0 = max(float(since_s), self.settled_at)
            lower = [p for p in self.peers.values() if p.live and p.vehicle_id < self.vehicle_id]
            if self._now_s < t0 + len(lower) * 1.5 / self.cfg.publish_rate_hz:
                return False
            moving = all(len(p.plan) >= 2 or p.flags & FLAG_DONE or p.plan_moved for p in lower)
            return moving or self._now_s >= t0 + self.cfg.loss_timeout_s

    @property
    def now_s(self) -> float | None:
        """The time of the last ``step``."""
        with self._lock:
            return self._now_s

    def target(self) -> int | None:
        with self._lock:
            return self.auction.target()

    def others_points(self) -> np.ndarray:
        """Every other live member's last position, its position predicted from its velocity
        now and one publish period later, and its announced next waypoints (m, 2): the
        horizontal barrier acts on all members (the layers are the second barrier)."""
        pts = []
        with self._lock:
            now = self._now_s
            for p in self.live_peers():
                x = np.asarray(p.position_ned[:2], dtype=float)
                v = np.asarray(p.velocity, dtype=float)
                age = 0.0 if now is None else max(now - p.last_heard_s, 0.0)
                ahead = age + 1.0 / self.cfg.publish_rate_hz
                pts += [x.reshape(1, 2), (x + v * age).reshape(1, 2), (x + v * ahead).reshape(1, 2), p.plan.reshape(-1, 2)]
        return np.concatenate(pts) if pts else np.zeros((0, 2))

    def others_segments(self) -> np.ndarray:
        """Every other live member's committed path as segments (m, 2, 2): from its last
        position through its announced waypoints, and its track predicted from its velocity
        until two publish periods after now (a leg decided now is flown before its next
        message can tell of a new waypoint)."""
        segs = []
        with self._lock:
            now = self._now_s
            for p in self.live_peers():
                x = np.asarray(p.position_ned[:2], dtype=float).reshape(1, 2)
                path = np.concatenate([x, p.plan.reshape(-1, 2)])
                if len(path) >= 2:
                    segs.append(np.stack([path[:-1], path[1:]], 1))
                age = 0.0 if now is None else max(now - p.last_heard_s, 0.0)
                ahead = x + np.asarray(p.velocity, dtype=float) * (age + 2.0 / self.cfg.publish_rate_hz)
                segs.append(np.stack([x, ahead], 1))
        return np.concatenate(segs) if segs else np.zeros((0, 2, 2))

    def member_starts(self) -> dict[int, np.ndarray]:
        """{vehicle id: position (2,)} of this member and every live one, this member's own
        rounded as on the wire (float32 in the shared frame), so every member computes alike."""
        with self._lock:
            out = {p.vehicle_id: np.asarray(p.position_ned[:2], dtype=float) for p in self.live_peers()}
            if self.position_xy is not None:
                wire = np.float32(self.position_xy + self.home[:2]).astype(float)
                out[self.vehicle_id] = wire - self.home[:2]
        return out

    def nearest(self, position_ned) -> tuple[float, float, int] | None:
        """``separation.SeparationSource``: the live member horizontally nearest to
        ``position_ned`` among those within ``vertical_separation_m`` of its altitude (else
        among all): (horizontal m, vertical m, id), or None."""
        best, key = None, None
        x = np.asarray(position_ned, dtype=float).reshape(3)
        for p in self.live_peers():
            if p.flags & FLAG_GROUNDED:  # on the ground: not a flyer to keep separated from
                continue
            q = np.asarray(p.position_ned, dtype=float)
            dh, dv = math.hypot(x[0] - q[0], x[1] - q[1]), abs(x[2] - q[2])
            k = (dv >= self.vertical_separation_m, dh)
            if key is None or k < key:
                best, key = (dh, dv, p.vehicle_id), k
        return best

    # -- the fleet's side --------------------------------------------------------------------
    def step(self, now_s: float) -> bool:
        """Read, merge, check membership, auction, and publish when due. True if it published."""
        with self._lock:
            if self._first_step_s is None:
                self._first_step_s = float(now_s)
            self._now_s = float(now_s)
            for data in self.bus.receive():
                try:
                    m = decode(data)
                except FleetMessageError:
                    self.refused += 1
                    continue
                self._take(m, now_s)
            for p in self.peers.values():
                if p.live and now_s - p.last_heard_s > self.cfg.loss_timeout_s:
                    p.live = False
                    self.events.append((now_s, "lost", p.vehicle_id))
            self._auction()
            if now_s < self._next_publish:
                return False
            self._next_publish = now_s + 1.0 / self.cfg.publish_rate_hz
            self.bus.publish(encode(self._message(now_s)))
            return True

    def _to_local(self, m: FleetMessage) -> FleetMessage:
        """``m`` (shared frame) in this member's local frame."""
        if not np.any(self.home):
            return m
        h = self.home
        return dataclasses.replace(m, position_ned=tuple(float(x) for x in np.asarray(m.position_ned) - h),
                                   segments=np.asarray(m.segments, dtype=float).reshape(-1, 2, 2) - h[:2],
                                   plan=np.asarray(m.plan, dtype=float).reshape(-1, 2) - h[:2])

    def _take(self, m: FleetMessage, now_s: float) -> None:
        if m.vehicle_id == self.vehicle_id:
            return
        m = self._to_local(m)
        self.received += 1
        p = self.peers.get(m.vehicle_id)
        if p is None or not p.live:
            self.events.append((now_s, "joined", m.vehicle_id))
        if p is None:
            p = Peer(m.vehicle_id, now_s, m.position_ned, m.plan, m.claims)
            self.peers[m.vehicle_id] = p
        p.live = True
        p.last_heard_s = now_s
        newest = not p.seqs or m.seq > max(p.seqs)
        p.seqs = {s for s in p.seqs if s > m.seq - 64} | {m.seq}
        if newest:  # the state is the newest message's; an older one only brings segments
            if p.sent_s is not None and m.time_s > p.sent_s:
                dt = m.time_s - p.sent_s
                p.velocity = ((m.position_ned[0] - p.position_ned[0]) / dt, (m.position_ned[1] - p.position_ned[1]) / dt)
            p.sent_s = m.time_s
            if len(p.plan) and len(m.plan) and not np.array_equal(p.plan[:1], m.plan[:1]):
                p.plan_moved = True
            p.position_ned, p.plan, p.flags, p.map_version = m.position_ned, m.plan, m.flags, m.map_version
            p.claims = m.claims if m.map_version == self.map_version else ()
            ack = dict(m.acks).get(self.vehicle_id, 0)
            if ack != p.ack_of_me:
                p.ack_of_me, p.ack_since_s = ack, now_s
        self.coverage.receive(m)

    def _auction(self) -> None:
        if len(self.tasks) == 0 or self.position_xy is None:
            return
        if self._coverage_at is not None:
            c = np.asarray(self._coverage_at(self._samples), dtype=float)
        else:
            c = np.zeros_like(self._base)
        worth, frac = task_worth(self._base, c)
        if self.auction.update(self.position_xy, worth, frac, self.others_claims()):
            self.assignment_version += 1

    def give_up(self, task: int) -> None:
        with self._lock:
            self.auction.give_up(task)
            self.assignment_version += 1

    def _message(self, now_s: float) -> FleetMessage:
        own = len(self.coverage.own)
        start = self._sent_upto
        period = 1.0 / self.cfg.publish_rate_hz
        stuck = [p.ack_of_me for p in self.peers.values()
                 if p.live and p.ack_of_me < self._sent_upto and now_s - p.ack_since_s >= 2.0 * period]
        if stuck:
            start = min(stuck)
        first, segs, version = self.coverage.own_range(start, self.cfg.max_segments_per_message)
        self._sent_upto = max(self._sent_upto, min(first + len(segs), own))
        self.seq += 1
        xy = self.position_xy if self.position_xy is not None else np.zeros(2)
        pos, flags, plan = (np.array([xy[0], xy[1], -self.altitude_m]), 0, None) if self.located is None else self.located
        plan = self.plan if plan is None else plan
        h = self.home  # on the wire: the shared frame
        return FleetMessage(
            vehicle_id=self.vehicle_id, seq=self.seq, map_version=version, time_s=float(now_s),
            position_ned=tuple(float(c) for c in pos + h),
            first_segment=first, segments=np.asarray(segs, dtype=float).reshape(-1, 2, 2) + h[:2],
            plan=plan + h[:2], claims=self.auction.claims(), acks=self.coverage.acks(),
            flags=(FLAG_DONE if self.done else 0) | flags)
