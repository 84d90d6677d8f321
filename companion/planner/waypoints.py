"""§3.3.1, Fig. 3.7: the waypoint generation state machine, one waypoint per call.

States (SPEC §5): 1 ``GLOBAL`` and 2 ``LOCAL`` (the hybrid algorithm's iterates are the
waypoints, tagged with the mode that produced them), 3 ``SPIRAL_FIT`` (the least-squares fit
at the stop point; its waypoint is the fitted centre) and 4 ``SPIRAL`` (the CLV spiral).

* 1 <-> 2 when the supervisor switches; 2 -> 3 when consecutive iterates move less than
  ``stall_distance_m``. **Choice**: a stall in state 1 is a stop too (the adaptive step
  settles on a peak flatter than ``m`` without the supervisor ever switching; without it the
  generator would hover there forever). So is ``max_iter`` iterations without a stop.
* 3 -> 4 at once. 4 -> 1 when the angle between ``grad h`` at the new waypoint and
  ``center - waypoint`` exceeds ``exit_angle_deg``, or ``h(waypoint) < exit_ratio * h(center)``,
  or the spiral has grown past the map's diagonal. Coverage mode adds (choice):
  ``h(waypoint) < coverage_exit_ratio *`` the highest residual among the candidate points at
  the spiral's start (better uncertainty is waiting elsewhere). In coverage mode the angle and
  value tests read the residual map, which stays as it was at the spiral's start until the
  spiral ends (so the spiral's own footprint does not end it; earlier coverage does).
* ``update_map`` (SPEC §5): in state 2 the generator stays local only if the supervisor still
  says local at the last waypoint; in states 3/4 the spiral goes on only if the last waypoint
  is in a non-plateau region (supervisor local), else state 1; state 1 restarts the global
  method. The optimizer restarts on the new map at the last waypoint, which is also the first
  point of the new map's disc union (eq. 1.4); the union of eq. 1.2 starts empty.

Modes (``PlannerConfig.mode``): ``thesis`` runs exactly this on the map with ``method``.
``coverage`` runs it with ``coverage_method`` (default A+TRN, see ``PlannerConfig``) on
``ResidualMap(map, coverage)``: the emitted path (and ``observe``d positions) is swept with the
sensor radius into a coverage field, committed whenever the optimizer restarts (after a spiral,
a jump, a new map), so a climb never sees its own footprint. At a stop the generator spirals
only if the point is mostly uncovered (``c < 1/2``), neither it nor its fitted centre is
within ``Dr/2`` of an earlier centre on this map, the first ring a spiral there would fly
(radius ``2 r``) is at most ``coverage_spiral_max_covered`` covered (a spiral against covered
ground sweeps it again), and its residual is at least ``exit_ratio`` times the best residual
among the map's candidate points (``peaks.candidate_points``); otherwise it *jumps*:
straight-line GLOBAL waypoints to the candidate with the best ``residual / (distance + T)``,
``T = coverage_transit_horizon_m`` (each candidate is headed for once), then a fresh climb.
Coverage mode's spiral is ``spiral.StadiumSpiral`` (``coverage_spiral``): rings ``2 r`` apart
in every direction (the sensor's swath: no gaps, no overlap, where eq. 3.24's ellipse with
``a * b = 1`` has rings ``Dr a`` apart on its major axis) around a core segment along the
fitted major axis, half-length ``s1 - s2`` from the fitted curvatures; its angle exit measures
toward the nearest core point. An optimizer step longer than ``max_step_m`` is cut to
it, halved until the residual increases, and the optimizer restarts there: the residual's
covered edges are stiffer than the map's ``L``, and Table 2.1 steps would bounce off them.

Spacing for flight (choice): an iterate farther than ``waypoint_spacing_m`` from the last
waypoint is reached through evenly spaced intermediate waypoints (same state); iterates
within ``stall_distance_m`` of the last waypoint are not emitted. Every waypoint is clipped
to the map bounds (an iterate clipped at the boundary restarts the optimizer there).

``done``: thesis mode - the optimizer stopped on a centre already spiralled on this map (the
thesis would circle the same peak forever) or on a zero plateau; coverage mode - no candidate
point has residual uncertainty left (above 1e-3 of the highest candidate's). Once done,
``next_waypoint`` returns the last waypoint again until ``update_map``.

Cost: one call is a few map queries (one optimizer step or one spiral point) plus marking the
swept capsule on the local coverage raster, independent of the map's size. Rare calls cost
more: the candidate points are computed once per map at the first coverage-mode stop (tens of
ms on a 2000x2000 grid) and every stop evaluates the residual at them (about 0.3 ms).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from companion.planner.settings import PlannerConfig
from companion.maps import GridMap
from companion.planner.hybrid import LOCAL as OPT_LOCAL
from companion.planner.hybrid import HybridOptimizer
from companion.planner.oracle import map_oracle
from companion.planner.peaks import Candidates
from companion.planner.residual import CoverageField, ResidualMap
from companion.planner.spiral import ClvSpiral, StadiumSpiral, fit_cell, fit_quadratic

__all__ = ["Waypoint", "WaypointGenerator", "GLOBAL", "LOCAL", "SPIRAL_FIT", "SPIRAL", "STATES"]

GLOBAL, LOCAL, SPIRAL_FIT, SPIRAL = "GLOBAL", "LOCAL", "SPIRAL_FIT", "SPIRAL"
STATES = (GLOBAL, LOCAL, SPIRAL_FIT, SPIRAL)


@dataclass(frozen=True)
class Waypoint:
    """One waypoint: ``xy`` (north, east) m (a read-only array), the state that produced it,
    its running ``index`` and the ``map_index`` of the map it was planned on (0 = the first)."""

    xy: np.ndarray
    state: str
    index: int
    map_index: int


class WaypointGenerator:
    """The Fig. 3.7 state machine over ``umap`` from ``start`` (north, east) m.

    The first ``next_waypoint()`` returns ``start`` (clipped to the bounds). ``covered_waypoints()``
    gives the waypoints of each map's disc union (eq. 1.2, radius ``config.sensor_radius_m``).
    """

    def __init__(self, umap, config: PlannerConfig | None = None, start=(0.0, 0.0)):
        self.config = config if config is not None else PlannerConfig()
        self.coverage_mode = self.config.mode == "coverage"
        self._history: list[list[np.ndarray]] = []
        self._spiral_centres: list[list[np.ndarray]] = []
        self._spirals: list[list[list]] = []  # per map: [ClvSpiral, last gamma flown]
        self._queue: deque[tuple[np.ndarray, str]] = deque()
        self._index = 0
        self._last_wp: Waypoint | None = None
        self.map_index = -1
        self._install(umap)
        self._last = self._clip(np.asarray(start, dtype=float).reshape(2))
        if not np.all(np.isfinite(self._last)):
            raise ValueError(f"start must be finite, got {start!r}")
        self._opt.reset(self._last)
        self._state = self._opt_state()
        self._queue.append((self._last.copy(), self._state))
        self._first = True

    # -- public ----------------------------------------------------------------------------
    @property
    def state(self) -> str:
        """The machine's current state (that of the next waypoint it will compute)."""
        return self._state

    @property
    def done(self) -> bool:
        return self._done

    @property
    def surface(self):
        """The map the machine climbs: the map itself (thesis) or the residual map (coverage)."""
        return self._surface

    @property
    def spiral(self) -> ClvSpiral | StadiumSpiral | None:
        """The current (or last) spiral of this map, if any."""
        return self._spiral

    def spiral_centres(self, map_index: int | None = None) -> np.ndarray:
        """Centres of the spirals flown on a map (default: the current one), shape (n, 2)."""
        c = self._spiral_centres[self.map_index if map_index is None else map_index]
        return np.array(c).reshape(-1, 2)

    def spirals(self, map_index: int | None = None) -> list[tuple[ClvSpiral | StadiumSpiral, int]]:
        """The spirals flown on a map (default: the current one) with the last ``gamma`` reached."""
        return [(sp, g) for sp, g in self._spirals[self.map_index if map_index is None else map_index]]

    def covered_waypoints(self, map_index: int | None = None) -> np.ndarray:
        """Eq. 1.2: the waypoints whose discs form a map's union (default: the current map).
        The first point of map k > 0 is the last waypoint of map k - 1 (eq. 1.4)."""
        h = self._history[self.map_index if map_index is None else map_index]
        return np.array(h).reshape(-1, 2)

    @property
    def num_maps(self) -> int:
        return len(self._history)

    def next_waypoint(self) -> Waypoint:
        """Compute and return the next waypoint (one per call)."""
        if not self._queue and self._reset_at is not None:
            self._restart(self._reset_at)
        if self._queue:
            return self._emit(*self._queue.popleft())
        if self._done:
            return self._last_wp  # type: ignore[return-value]
        for _ in range(16):  # a jump onto the current point or a finish computes no waypoint
            if self._state == SPIRAL_FIT or self._state == SPIRAL:
                wp = self._spiral_step()
            else:
                wp = self._optimizer_step()
            if wp is not None or self._done:
                break
            if self._queue:
                return self._emit(*self._queue.popleft())
        return wp if wp is not None else self._last_wp  # type: ignore[return-value]

    def update_map(self, new_map) -> None:
        """A new map arrives (SPEC §5 rules per state; union of eq. 1.2 reset; eq. 1.4)."""
        state = self._state
        spiral, fit_point, gamma = self._spiral, self._fit_point, self._gamma
        self._install(new_map)
        if not self._first:  # (before the first waypoint, the start is still to be emitted)
            self._history[-1].append(self._last.copy())  # eq. 1.4
        x = self._clip(self._last)
        local_here = self._opt.supervisor_wants_local(x)
        self._opt.reset(x)
        if state in (SPIRAL_FIT, SPIRAL) and local_here and spiral is not None:
            if state == SPIRAL_FIT:
                self._start_spiral(fit_point)
            else:
                self._spiral, self._gamma = spiral, gamma
                self._spiral_centres[-1].append(spiral.center.copy())
                self._spirals[-1].append([spiral, self._gamma])
                self._h_center = float(self._surface.value(spiral.center))
                self._spiral_floor = self.config.exit_ratio * self._h_center
            self._state = state
        else:
            self._state = self._opt_state()
        if self._first:
            self._queue.append((self._last.copy(), self._state))

    def observe(self, position_xy) -> None:
        """The sensor was at ``position_xy`` (the flown trajectory): coverage mode sweeps the path
        from the previous observation (visible at the next optimizer restart). Thesis mode
        ignores it (its waypoints follow the map alone)."""
        p = np.asarray(position_xy, dtype=float).reshape(2)
        if not self.coverage_mode or not np.all(np.isfinite(p)):
            return
        if self._observed is None:
            self._field.add_segment(p, p)
            self._observed = p
        elif math.hypot(*(p - self._observed)) >= 0.5 * self._field.cell:
            self._field.add_segment(self._observed, p)
            self._observed = p

    # -- installation ----------------------------------------------------------------------
    def _install(self, umap) -> None:
        cfg = self.config
        self._map = umap
        self.map_index += 1
        self._history.append([])
        self._spiral_centres.append([])
        self._spirals.append([])
        self._field = CoverageField(umap.bounds, cfg.sensor_radius_m)
        self._surface = ResidualMap(umap, self._field) if self.coverage_mode else umap
        dx = umap.resolution if isinstance(umap, GridMap) else cfg.second_difference_step
        self._opt = HybridOptimizer(
            self._surface,
            cfg.coverage_method if self.coverage_mode else cfg.method,
            adaptive_local=cfg.adaptive_local,
            a0=cfg.adaptive_a0,
            up=cfg.adaptive_up,
            down=cfg.adaptive_down,
            dx=dx,
            oracle=map_oracle(umap),
        )
        b = umap.bounds
        self._diagonal = math.hypot(b[1] - b[0], b[3] - b[2])
        self._candidates = Candidates(umap)
        self._queue.clear()
        self._reset_at: np.ndarray | None = None
        self._spiral: ClvSpiral | StadiumSpiral | None = None
        self._fit_point = None
        self._gamma = 0
        self._h_center = self._spiral_floor = 0.0
        self._done = False
        self._observed = None

    # -- helpers ---------------------------------------------------------------------------
    def _clip(self, x: np.ndarray) -> np.ndarray:
        b = self._map.bounds
        return np.array([min(max(x[0], b[0]), b[1]), min(max(x[1], b[2]), b[3])])

    def _opt_state(self) -> str:
        return LOCAL if self._opt.mode == OPT_LOCAL else GLOBAL

    def _emit(self, xy: np.ndarray, state: str) -> Waypoint:
        xy = self._clip(xy)
        if self._first:
            self._first = False
            self._field.add_segment(xy, xy)
        else:
            self._field.add_segment(self._last, xy)
        self._last = xy
        self._history[-1].append(xy.copy())
        out = xy.copy()
        out.setflags(write=False)
        wp = Waypoint(out, state, self._index, self.map_index)
        self._index += 1
        self._last_wp = wp
        return wp

    def _emit_towards(self, x: np.ndarray, state: str, spacing: float | None = None) -> Waypoint:
        """Emit ``x``, through evenly spaced intermediate waypoints if it is far (choice)."""
        cap = self.config.waypoint_spacing_m if spacing is None else spacing
        d = math.hypot(*(x - self._last))
        n = int(math.ceil(d / cap - 1e-9)) if cap > 0 and d > cap else 1
        start = self._last.copy()
        for k in range(1, n + 1):
            self._queue.append((start + (x - start) * (k / n), state))
        return self._emit(*self._queue.popleft())

    def _restart(self, x: np.ndarray) -> None:
        """Make the path so far visible in the residual map and restart the optimizer at ``x``."""
        self._reset_at = None
        self._field.commit()
        self._opt.reset(x)
        self._state = self._opt_state()

    def _covered_around(self, x: np.ndarray) -> float:
        """Mean coverage at 16 points of the circle of radius 2 r around ``x`` (the first ring a
        spiral there would fly); points outside the bounds count as covered."""
        r = self.config.sensor_radius_m
        ang = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
        pts = x + 2.0 * r * np.stack([np.cos(ang), np.sin(ang)], -1)
        b = self._map.bounds
        inside = (pts[:, 0] >= b[0]) & (pts[:, 0] <= b[1]) & (pts[:, 1] >= b[2]) & (pts[:, 1] <= b[3])
        cov = np.where(inside, np.asarray(self._field.evaluate(pts), dtype=float), 1.0)
        return float(cov.mean())

    def _near_earlier_centre(self, x: np.ndarray) -> bool:
        limit = 0.5 * self.config.spiral_radius_step_m
        return any(math.hypot(*(x - c)) < limit for c in self._spiral_centres[-1])

    # -- states 1 and 2 ----------------------------------------------------------------------
    def _optimizer_step(self) -> Waypoint | None:
        cfg = self.config
        x = self._opt.x
        for _ in range(cfg.max_steps_per_waypoint):
            prev = self._opt.x.copy()
            x, _ = self._opt.step()
            xc = self._clip(x)
            step = math.hypot(*(xc - prev))
            if self.coverage_mode and cfg.max_step_m > 0 and step > cfg.max_step_m:
                xc = self._trust_step(prev, (xc - prev) / step)
            if xc[0] != x[0] or xc[1] != x[1]:
                self._opt.reset(xc)  # the constraint phi in X (or the step cap): restart there
            x = xc
            self._state = self._opt_state()
            if math.hypot(*(x - prev)) < cfg.stall_distance_m or self._opt.iteration >= cfg.max_iter:
                return self._on_stop(x)
            if math.hypot(*(x - self._last)) >= cfg.stall_distance_m:
                return self._emit_towards(x, self._state)
        return self._emit_towards(x, self._state)

    def _trust_step(self, prev: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Coverage mode's step cap (choice): from ``prev`` along ``direction``, the longest of
        ``max_step_m``, its half, quarter, ... that increases the residual (down to the stall
        distance, which then ends the climb)."""
        cfg = self.config
        h0 = float(self._surface.value(prev))
        t = cfg.max_step_m
        while t > cfg.stall_distance_m:
            cand = self._clip(prev + direction * t)
            if float(self._surface.value(cand)) > h0:
                return cand
            t *= 0.5
        return self._clip(prev + direction * t)

    def _on_stop(self, x: np.ndarray) -> Waypoint | None:
        """The optimizer stopped at ``x``: fit and spiral, jump (coverage) or finish.

        A stop on (or fitted onto) a centre already spiralled on this map never spirals again."""
        if self.coverage_mode:
            fit = None
            if float(self._field.evaluate(x)) < 0.5 and float(self._surface.value(x)) > 0:
                fit = self._fit(x)
                if self._near_earlier_centre(x) or self._near_earlier_centre(self._clip(fit.center)):
                    fit = None
                elif self._covered_around(self._clip(fit.center)) > self.config.coverage_spiral_max_covered:
                    fit = None
            if fit is not None:
                best = self._best_candidate(commit=False)
                ratio = max(self.config.exit_ratio, self.config.coverage_exit_ratio)
                if best is None or float(self._surface.value(x)) >= ratio * best[3]:
                    return self._enter_fit(x, fit)
            return self._jump()
        if not float(self._map.value(x)) > 0:
            self._done = True
            return None
        fit = self._fit(x)
        if self._near_earlier_centre(x) or self._near_earlier_centre(self._clip(fit.center)):
            self._done = True
            return None
        return self._enter_fit(x, fit)

    # -- coverage mode's jump ----------------------------------------------------------------
    def _best_candidate(self, commit: bool = True):
        """``peaks.Candidates.best`` from the last waypoint (after a commit if asked)."""
        if commit:
            self._field.commit()
        return self._candidates.best(self._surface, self._field, self._last, self.config.coverage_transit_horizon_m)

    def _jump(self) -> Waypoint | None:
        """Head straight for the best candidate (each candidate is jumped to at most once)."""
        best = self._best_candidate(commit=True)
        if best is None:
            self._done = True
            return None
        i, target = best[0], best[1]
        self._candidates.consume(i)
        self._state = GLOBAL
        if math.hypot(*(target - self._last)) < self.config.stall_distance_m:
            self._restart(target)
            return None  # next_waypoint() climbs from here
        self._reset_at = target
        spacing = self.config.waypoint_spacing_m or self.config.spiral_speed
        return self._emit_towards(target, GLOBAL, spacing)

    # -- states 3 and 4 ----------------------------------------------------------------------
    def _fit(self, x: np.ndarray):
        """Eq. 3.20–3.21 at ``x`` on the surface the optimizer climbed."""
        cfg = self.config
        return fit_quadratic(self._surface, x, cfg.fit_half_width_cells, fit_cell(self._map, cfg.fit_cell_m))

    def _enter_fit(self, x: np.ndarray, fit) -> Waypoint:
        """State 3: the least-squares fit at the stop point; its waypoint is the centre."""
        self._fit_point = x.copy()
        self._start_spiral(x, fit)
        self._state = SPIRAL_FIT  # (the climb's footprint is committed when the spiral ends)
        return self._emit(self._spiral.center.copy(), SPIRAL_FIT)  # type: ignore[union-attr]

    def _start_spiral(self, x: np.ndarray, fit=None) -> None:
        cfg = self.config
        fit = self._fit(x) if fit is None else fit
        center = self._clip(fit.center)
        if self.coverage_mode and cfg.coverage_spiral == "stadium":
            # rings 2 r apart everywhere: the sensor's swath, no gaps and no overlap
            self._spiral = StadiumSpiral(
                center, fit.shape, self._stadium_half_length(fit, center), cfg.spiral_speed, 2.0 * cfg.sensor_radius_m
            )
        else:
            self._spiral = ClvSpiral(center, fit.shape, cfg.spiral_speed, cfg.spiral_radius_step_m)
        self._spiral_centres[-1].append(center.copy())
        self._spirals[-1].append([self._spiral, 0])
        self._gamma = 0
        self._h_center = float(self._surface.value(center))
        self._spiral_floor = self.config.exit_ratio * self._h_center
        if self.coverage_mode and self.config.coverage_exit_ratio > 0:
            best = self._best_candidate(commit=False)
            if best is not None:
                self._spiral_floor = max(self._spiral_floor, self.config.coverage_exit_ratio * best[3])

    def _stadium_half_length(self, fit, center: np.ndarray) -> float:
        """The core half-length of coverage mode's spiral: ``s1 - s2``, the difference of the
        fitted peak's spreads along its axes (a Gaussian peak ``f (1 - x^2 / (2 s^2))`` has
        curvature ``f / (2 s^2)``), so the ring at distance ``s2`` follows the ``s1 x s2``
        contour; 0 for a round peak or a failed fit, capped."""
        cfg = self.config
        if not fit.shape.elliptic:
            return 0.0
        lam = np.linalg.eigvalsh(-0.5 * (fit.Q + fit.Q.T))
        f = float(self._surface.value(center))
        if not (lam[0] > 0 and f > 0):
            return 0.0
        s1, s2 = math.sqrt(f / (2.0 * lam[0])), math.sqrt(f / (2.0 * lam[1]))
        return min(cfg.coverage_stadium_scale * (s1 - s2), cfg.coverage_stadium_max_half_length_m)

    def _spiral_exit(self, p: np.ndarray, gamma: int) -> bool:
        """State 4 -> 1 (SPEC §5): gradient angle, value ratio, or the spiral outgrew the map."""
        cfg = self.config
        sp = self._spiral
        g = np.asarray(self._surface.gradient(p), dtype=float)
        v = (sp.core_point(p) if self.coverage_mode else sp.center) - p  # type: ignore[union-attr]
        ng, nv = math.hypot(*g), math.hypot(*v)
        if ng > 0 and nv > 0:
            cos = float(g @ v) / (ng * nv)
            if math.degrees(math.acos(max(-1.0, min(1.0, cos)))) > cfg.exit_angle_deg:
                return True
        if float(self._surface.value(p)) < self._spiral_floor:
            return True
        return sp.extent(gamma) > self._diagonal  # type: ignore[union-attr]

    def _spiral_step(self) -> Waypoint | None:
        """State 4: the next spiral point (points clipped onto the last waypoint are skipped)."""
        for _ in range(self.config.max_steps_per_waypoint):
            self._gamma += 1
            self._spirals[-1][-1][1] = self._gamma
            p = self._clip(self._spiral.point(self._gamma))  # type: ignore[union-attr]
            self._state = SPIRAL
            if self._spiral_exit(p, self._gamma):
                self._state = GLOBAL
                self._reset_at = p.copy()
                return self._emit(p, SPIRAL)
            if math.hypot(*(p - self._last)) >= self.config.stall_distance_m:
                return self._emit(p, SPIRAL)
        return self._emit(p, SPIRAL)
