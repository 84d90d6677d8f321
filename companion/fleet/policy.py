"""``FleetPolicy``: the coverage stop policy of a fleet member (issue 18).

The member climbs the fleet's residual map (its own and the others' footprints) like
``CoveragePolicy``, with the peaks another member wins masked (``surface.ClaimedSurface``: the
claims are read again at every stop, when the optimizer restarts, never under a climb), and
the auction (``FleetNode``) steering where it stops:

* it spirals at a stop only outside the claim disc (``claim_radius_m``) of every task another
  member wins now, and, while it has a target (the first task of its bundle), only on that
  target's disc;
* otherwise it jumps to its target's peak (at most once per task: a second stop there without
  a spiral gives the task up), or, with no target, to the best candidate outside the others'
  discs (the coverage rule ``residual / (distance + T)``); with none left it finishes.

With ``fleet.lane_sweep`` (sixth pass, on by default) a member with a target and peers flies,
instead of the jump to the peak and the spiral, *lanes* over its target's disc: lines a swath
times ``0.9`` apart, each from the first to the last of its points whose residual (others'
claims masked) is at least ``lane_floor`` times the disc's highest, lane after lane from the
end nearest to it (a serpentine), as straight jumps with no climb between them; the lanes flown,
it gives the task up (the auction hands it the next). A member outbid for its task leaves it at
the end of the lane it is on (measured: lanes cut in 2 m pieces, to leave sooner, cost +0.01
on the time ratios).
"""

from __future__ import annotations

import math

import numpy as np

from companion.fleet.surface import ClaimedSurface
from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.peaks import candidate_points
from companion.planner.stop_policy import FINISH, Finish, Jump, Spiral

__all__ = ["FleetPolicy"]


class FleetPolicy(CoveragePolicy):
    """``CoveragePolicy`` that respects the others' claims (module docstring); ``node`` gives
    ``cfg`` (its ``FleetConfig``), ``tasks`` (n, 2), ``target()``, ``blocked_tasks()``,
    ``live_peers()`` and ``give_up(task)``."""

    def __init__(self, node, claim_radius_m: float, target_max_covered: float = 0.4) -> None:
        super().__init__()
        self.target_max_covered = float(target_max_covered)
        self.node = node
        self.radius = float(claim_radius_m)
        self._points: np.ndarray | None = None
        self._alive = np.zeros(0, dtype=bool)
        self._jumped: set[int] = set()
        self.lane_sweep = bool(node.cfg.lane_sweep)
        self.lane_floor = float(node.cfg.lane_floor)
        self._lanes: list[np.ndarray] = []  # the lane points still to fly, of task _lane_task
        self._lane_task: int | None = None

    def surface(self, umap, field) -> ClaimedSurface:
        self._surface = ClaimedSurface(super().surface(umap, field), self._claimed(), sigma=0.6 * self.radius)
        return self._surface

    def _claimed(self) -> np.ndarray:
        t = self.node.tasks
        return t[sorted(k for k in self.node.blocked_tasks() if k < len(t))].reshape(-1, 2)

    def install(self, umap) -> None:
        super().install(umap)
        self._points = None
        self._jumped = set()
        self._lanes, self._lane_task = [], None

    def _in_disc(self, x: np.ndarray, tasks) -> bool:
        t = self.node.tasks
        return any(math.hypot(*(x - t[k])) <= self.radius for k in tasks if k < len(t))

    def _blocked_mask(self, pts: np.ndarray) -> np.ndarray:
        t = self.node.tasks
        blocked = [k for k in self.node.blocked_tasks() if k < len(t)]
        if not blocked:
            return np.zeros(len(pts), dtype=bool)
        d = np.hypot(pts[:, None, 0] - t[blocked][None, :, 0], pts[:, None, 1] - t[blocked][None, :, 1])
        return np.any(d <= self.radius, axis=1)

    def _free_candidate(self, machine):
        """The best candidate outside the others' discs: (point, residual) or None."""
        if self._points is None:
            self._points = candidate_points(machine.umap)
            self._alive = np.ones(len(self._points), dtype=bool)
        pts = self._points
        machine.field.commit()
        vals = np.asarray(machine.surface.value(pts), dtype=float)
        cov = np.asarray(machine.field.evaluate(pts), dtype=float)
        h_ref = float(np.max(np.asarray(machine.umap.value(pts), dtype=float), initial=0.0))
        ok = self._alive & (cov < 0.5) & (vals > 1e-3 * h_ref) & ~self._blocked_mask(pts)
        if not np.any(ok):
            return None
        dist = np.hypot(*(pts - machine.last_xy).T)
        score = np.where(ok, vals / (dist + machine.config.coverage_transit_horizon_m), -np.inf)
        i = int(np.argmax(score))
        self._alive[i] = False  # each candidate is headed for once (as in CoveragePolicy)
        return pts[i].copy(), float(vals[i])

    def cap_step(self, machine, prev: np.ndarray, x: np.ndarray, step: float) -> np.ndarray:
        """The coverage step cap, except while this member has a target it has not headed for
        yet and is outside the target's disc: no step (the climb stops at once, and ``on_stop``
        jumps to the target), so a member goes straight to its task instead of climbing the
        ground it shares with the others first (from the start, after a spiral)."""
        target = self.node.target()
        if target is not None and target not in self._jumped and not self._in_disc(prev, [target]) and self.node.live_peers():
            return np.asarray(prev, dtype=float).copy()
        if self._lanes and self._lane_task == target:  # lanes to fly: no climb between them
            return np.asarray(prev, dtype=float).copy()
        return super().cap_step(machine, prev, x, step)

    def sweeping(self) -> int | None:
        """The task whose lanes this member flies now (from their start to the stop after the
        last one, while it is still its target; outbid, it leaves at the end of its lane), or
        None."""
        task = self._lane_task
        return task if task is not None and task == self.node.target() else None

    def lanes(self, machine, task: int, here) -> list[np.ndarray]:
        """The lane ends over ``task``'s disc (module docstring), in the order flown from ``here``."""
        machine.field.commit()
        c = self.node.tasks[task]
        fp = machine.footprint if machine.altitudes is None else machine.altitudes.planned_footprint()
        step = 0.9 * float(fp.swath)  # the sensor's swath (2 r for a disc), as the spiral's rings
        offs = np.arange(-self.radius + 0.5 * step, self.radius, step)
        rows = []
        for dn in offs:
            w = math.sqrt(max(self.radius ** 2 - dn * dn, 0.0))
            e = np.arange(c[1] - w, c[1] + w + 1e-9, 0.25)
            pts = np.stack([np.full(len(e), c[0] + dn), e], -1)
            rows.append((pts, np.asarray(machine.surface.value(pts), dtype=float)))
        top = max((float(v.max(initial=0.0)) for _, v in rows), default=0.0)
        lanes = []
        for pts, v in rows:
            ok = np.flatnonzero((v >= self.lane_floor * top) & (v > 0) & ~self._blocked_mask(pts))
            if len(ok):
                lanes.append((machine.clip(pts[ok[0]]), machine.clip(pts[ok[-1]])))
        if not lanes:
            return []
        here = np.asarray(here, dtype=float)
        if abs(lanes[-1][0][0] - here[0]) < abs(lanes[0][0][0] - here[0]):
            lanes = lanes[::-1]  # from the side nearest to it
        out: list[np.ndarray] = []
        west_first = math.hypot(*(lanes[0][0] - here)) <= math.hypot(*(lanes[0][1] - here))
        for a, b in lanes:
            for q in ((a, b) if west_first else (b, a)):
                if not out or math.hypot(*(q - out[-1])) > 1e-6:
                    out.append(q)
            west_first = not west_first
        return out

    def _max_covered(self, machine, target) -> float:
        """The covered share a spiral may overlap: more on this member's own target (others may
        have crossed it on their way; flying there and leaving it costs more)."""
        base = machine.config.coverage_spiral_max_covered
        return base if target is None or not self.node.live_peers() else max(base, self.target_max_covered)

    def on_stop(self, machine, x: np.ndarray) -> Spiral | Jump | Finish:
        self._surface.set_claims(self._claimed())  # the optimizer restarts after any decision
        target = self.node.target()
        if self.lane_sweep and target is not None and self.node.live_peers():
            if self._lane_task != target:
                self._lane_task, self._lanes = target, self.lanes(machine, target, x)
                self._jumped.add(target)
            if self._lanes:
                return Jump(self._lanes.pop(0))
            self.node.give_up(target)  # its lanes flown
            self._lane_task = target = None
        blocked = self.node.blocked_tasks()
        here_ok = not self._in_disc(x, blocked) and (target is None or self._in_disc(x, [target]))
        if here_ok and float(machine.field.evaluate(x)) < 0.5 and float(machine.surface.value(x)) > 0:
            fit = machine.fit(x)
            c = machine.clip(fit.center)
            if not (machine.near_earlier_centre(x) or machine.near_earlier_centre(c)
                    or self.covered_around(machine, c) > self._max_covered(machine, target)
                    or self._in_disc(c, blocked)):
                return Spiral(fit)
        if target is not None:
            if target not in self._jumped:
                self._jumped.add(target)
                return Jump(self.node.tasks[target].copy())
            self.node.give_up(target)
        best = self._free_candidate(machine)
        if best is None:
            return FINISH
        return Jump(best[0])

    def spiral_floor(self, machine, h_center: float) -> float:
        return machine.config.exit_ratio * h_center
