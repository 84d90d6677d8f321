"""§3.3.1, Fig. 3.7: the waypoint generation state machine, one waypoint per call.

States (SPEC §5): 1 ``GLOBAL`` and 2 ``LOCAL`` (the hybrid algorithm's iterates, tagged with
the mode that produced them), 3 ``SPIRAL_FIT`` (the least-squares fit at the stop point; its
waypoint is the fitted centre) and 4 ``SPIRAL``.

* 1 <-> 2 when the supervisor switches; 2 -> 3 when consecutive iterates move less than
  ``stall_distance_m``. **Choice**: a stall in state 1 is a stop too (the adaptive step can
  settle on a peak flatter than ``m``), and so is ``max_iter`` iterations without a stop.
* At a stop the **stop policy** (``stop_policy``; ``PlannerConfig.mode`` picks ``thesis_policy``,
  Fig. 3.7 on the map with ``method``, or ``coverage_policy``, on the residual of what the sensor
  footprint has not seen, with ``coverage_method``) says spiral, jump elsewhere or finish.
* 3 -> 4 at once. 4 -> 1 when the angle between ``grad h`` at the new waypoint and the policy's
  reference point exceeds ``exit_angle_deg``, ``h`` falls below the policy's floor (``exit_ratio
  * h(center)``), or the spiral outgrew the map's diagonal.
* ``update_map`` (SPEC §5): state 2 stays local only if the supervisor still says local at the
  last waypoint; states 3/4 go on spiralling only in a non-plateau region, else state 1. The
  optimizer restarts at the last (``committed``) waypoint, the first point of the new map's union
  (eq. 1.4). Issue 12: coverage carries over unless the map changed there; with ``committed`` the
  policy's ``after_replan`` climbs (``lead_in``), keeps the spiral or jumps (``replan_choice``).

Spacing (choice): an iterate farther than ``waypoint_spacing_m`` is reached through evenly spaced
waypoints; iterates within ``stall_distance_m`` of the last waypoint are not emitted; waypoints
are clipped to the bounds (a clipped iterate restarts the optimizer there). ``done``: the policy
finished; then ``next_waypoint`` repeats the last waypoint. Issue 15, ``altitude_plan``
(``altitude_plan.AltitudePlan``): a spiral (and a jump target) gets its own altitude, the
waypoints carry ``altitude_m`` (slope-limited), the plan's footprint is seen from it.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from companion.maps import GridMap
from companion.planner.altitude_plan import AltitudeField
from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.hybrid import LOCAL as OPT_LOCAL
from companion.planner.hybrid import HybridOptimizer
from companion.planner.lead_in import LeadIn, committed_points, travel_direction
from companion.planner.oracle import map_oracle
from companion.planner.plan_record import PlanRecord, Waypoint
from companion.planner.replan_choice import CLIMB
from companion.planner.revisit import RevisitPolicy
from companion.planner.residual import CoverageField
from companion.planner.settings import PlannerConfig, scale_lengths
from companion.planner.spiral import ClvSpiral, StadiumSpiral, fit_cell, fit_quadratic
from companion.planner.stop_policy import Finish, Jump, StopPolicy
from companion.planner.thesis_policy import ThesisPolicy
from companion.sensor import Footprint, as_footprint, looks_of

__all__ = ["Waypoint", "WaypointGenerator", "GLOBAL", "LOCAL", "SPIRAL_FIT", "SPIRAL", "STATES", "policy_for"]

GLOBAL, LOCAL, SPIRAL_FIT, SPIRAL = "GLOBAL", "LOCAL", "SPIRAL_FIT", "SPIRAL"
STATES = (GLOBAL, LOCAL, SPIRAL_FIT, SPIRAL)


def policy_for(mode: str, footprint=None) -> StopPolicy:
    """The stop policy of ``PlannerConfig.mode`` (coverage with ``looks: passes``: ``RevisitPolicy``)."""
    if mode == "thesis":
        return ThesisPolicy()
    if mode == "coverage":
        return RevisitPolicy() if looks_of(footprint) == "passes" else CoveragePolicy()
    raise ValueError(f"planner.mode: expected coverage or thesis, got {mode!r}")


class WaypointGenerator:
    """The Fig. 3.7 state machine over ``umap`` from ``start`` (north, east) m.

    The first ``next_waypoint()`` returns ``start`` (clipped to the bounds). ``covered_waypoints()``
    gives the waypoints of each map's union (eq. 1.2). ``footprint`` is the sensor (default the
    disc of ``config.sensor_radius_m``); ``policy`` overrides the mode's stop policy.
    """

    def __init__(self, umap, config: PlannerConfig | None = None, start=(0.0, 0.0),
                 footprint: Footprint | float | None = None, policy: StopPolicy | None = None, altitude_plan=None):
        self.footprint = as_footprint((config or PlannerConfig()).sensor_radius_m if footprint is None else footprint)
        self.altitudes = altitude_plan  # issue 15: an ``AltitudePlan`` (None: the footprint's altitude)
        self.config = scale_lengths(config or PlannerConfig(), self.footprint.swath)  # lengths per swath (issue 19)
        self.policy = policy if policy is not None else policy_for(self.config.mode, self.footprint)
        self.record = PlanRecord()
        self._queue: deque[tuple[np.ndarray, str]] = deque()
        self._index = 0
        self._last_wp: Waypoint | None = None
        self._lead: LeadIn | None = None
        self._field: CoverageField | None = None
        self._observed = None
        self.map_index = -1
        self._install(umap)
        self._last = self.clip(np.asarray(start, dtype=float).reshape(2))
        if not np.all(np.isfinite(self._last)):
            raise ValueError(f"start must be finite, got {start!r}")
        self._opt.reset(self._last)
        self._state = self._opt_state()
        self._queue.append((self._last.copy(), self._state))
        self._first = True

    # -- public ----------------------------------------------------------------------------
    state = property(lambda self: self._state, doc="The machine's state (that of the next waypoint it computes).")
    done = property(lambda self: self._done, doc="The policy finished.")
    surface = property(lambda self: self._surface, doc="The map climbed: the map (thesis) or the residual (coverage).")
    umap = property(lambda self: self._map, doc="The current map.")
    field = property(lambda self: self._field, doc="The coverage field of what the sensor swept (kept across maps).")
    last_xy = property(lambda self: self._last, doc="The last waypoint emitted (north, east).")

    spiral = property(lambda self: self._spiral, doc="The current (or last) spiral of this map, if any.")

    def spiral_centres(self, map_index: int | None = None) -> np.ndarray:
        """Centres of the spirals flown on a map (default: the current one), shape (n, 2)."""
        return self.record.spiral_centres(map_index)

    def spirals(self, map_index: int | None = None) -> list[tuple[ClvSpiral | StadiumSpiral, int]]:
        """The spirals flown on a map (default: the current one) with the last ``gamma`` reached."""
        return self.record.spirals(map_index)

    def covered_waypoints(self, map_index: int | None = None) -> np.ndarray:
        """Eq. 1.2: the waypoints whose footprints form a map's union (default: the current
        map). The first point of map k > 0 is the last waypoint of map k - 1 (eq. 1.4)."""
        return self.record.covered_waypoints(map_index)

    @property
    def num_maps(self) -> int:
        return self.record.num_maps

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

    def update_map(self, new_map, committed=None, *, reset_coverage: bool = False, changed=None) -> None:
        """A new map arrives (SPEC §5 rules per state; eq. 1.4; issue 12).

        ``committed``: the (north, east) waypoints already handed to the follower that the
        vehicle will still fly, oldest first; the new plan continues from the last of them in
        the direction of travel, turning by at most ``replan_max_turn_deg`` per waypoint, and
        the policy's ``after_replan`` says climb, keep the spiral or jump. Coverage: what the sensor swept stays seen on the new map, except everywhere with
        ``reset_coverage=True``, or where ``changed(points (..., 2)) -> bool`` says the map
        changed."""
        pts = committed_points(committed)
        heading = None if pts is None else travel_direction(pts, self.record.waypoints[-1])
        if pts is not None and not self._first:
            self._last = self.clip(pts[-1])
        state = self._state
        spiral, fit_point, gamma = self._spiral, self._fit_point, self._gamma
        self._install(new_map, reset_coverage=reset_coverage, changed=changed)
        if not self._first:  # (before the first waypoint, the start is still to be emitted)
            self.record.add_waypoint(self._last)  # eq. 1.4
        x = self.clip(self._last)
        local_here = self._opt.supervisor_wants_local(x)
        self._opt.reset(x)
        caught = spiral if state in (SPIRAL_FIT, SPIRAL) and local_here else None
        choice = CLIMB
        if heading is not None and not self._first:  # climb, keep the spiral, or jump (by mass per metre)
            ahead = None if caught is None else np.array([self.clip(caught.point(gamma + k)) for k in range(1, 9)])
            choice = self.policy.after_replan(self, x, heading, ahead)
        if caught is not None and choice.path is None and choice.keep_spiral:
            if state == SPIRAL_FIT:
                self._start_spiral(fit_point)
            else:
                self._spiral, self._gamma = caught, gamma
                self.record.add_spiral(caught, self._gamma)
                self._h_center = float(self._surface.value(caught.center))
                self._spiral_floor = self.config.exit_ratio * self._h_center
            self._state = state
        else:
            self._state = self._opt_state()
        if self._first:
            self._queue.append((self._last.copy(), self._state))
        elif choice.path is not None:  # turn-limited already: fly it, then climb afresh at its end
            self._state = GLOBAL
            self._queue.extend((self.clip(p), GLOBAL) for p in choice.path)
            self._reset_at = self.clip(choice.path[-1])
        elif heading is not None and self.config.replan_max_turn_deg < 180.0:
            step = self.config.waypoint_spacing_m or self.config.spiral_speed
            self._lead = LeadIn(heading, math.radians(self.config.replan_max_turn_deg), step)

    def observe(self, position_xy) -> None:
        """The sensor was at ``position_xy`` (the flown trajectory): coverage mode sweeps the path
        from the previous observation (visible at the next optimizer restart). Thesis mode
        ignores it (its waypoints follow the map alone)."""
        if self.policy.sweeps_observations:
            self._observed = self._field.sweep_observation(self._observed, position_xy)  # type: ignore[union-attr]

    def observe_pose(self, position_ned, attitude, speed: float = 0.0) -> None:
        """Issue 15: ``observe`` with the footprint actually flown: the sensor seen from
        ``position_ned`` (3,) at ``attitude`` (``[w, x, y, z]`` or roll, pitch, yaw rad), ``speed`` m/s."""
        if self.policy.sweeps_observations:
            self._observed = self._field.sweep_pose(self._observed, position_ned, attitude, speed, self.footprint)  # type: ignore[union-attr]

    # -- for the stop policies ------------------------------------------------------------
    def clip(self, x: np.ndarray) -> np.ndarray:
        """``x`` clipped to the map bounds."""
        b = self._map.bounds
        return np.array([min(max(x[0], b[0]), b[1]), min(max(x[1], b[2]), b[3])])

    def fit(self, x: np.ndarray):
        """Eq. 3.20–3.21 at ``x`` on the surface the optimizer climbed."""
        cfg = self.config
        return fit_quadratic(self._surface, x, cfg.fit_half_width_cells, fit_cell(self._map, cfg.fit_cell_m))

    def near_earlier_centre(self, x: np.ndarray) -> bool:
        """Within ``Dr / 2`` of a spiral centre of this map."""
        limit = 0.5 * self.config.spiral_radius_step_m
        return any(math.hypot(*(x - c)) < limit for c in self.record.spiral_centres())

    # -- installation ----------------------------------------------------------------------
    def _install(self, umap, reset_coverage: bool = False, changed=None) -> None:
        cfg = self.config
        self._map = umap
        self.map_index += 1
        self.record.new_map()
        old = self._field
        self._field = (CoverageField if self.altitudes is None else AltitudeField)(umap.bounds, self.footprint)
        if old is not None and not reset_coverage and self.policy.sweeps_observations:
            self._field.carry_from(old, changed)
        self._surface = self.policy.surface(umap, self._field)
        self.policy.install(umap)
        dx = umap.resolution if isinstance(umap, GridMap) else cfg.second_difference_step
        self._opt = HybridOptimizer(
            self._surface, self.policy.method(cfg), adaptive_local=cfg.adaptive_local, a0=cfg.adaptive_a0,
            up=cfg.adaptive_up, down=cfg.adaptive_down, dx=dx, oracle=map_oracle(umap),
        )
        b = umap.bounds
        self._diagonal = math.hypot(b[1] - b[0], b[3] - b[2])
        self._queue.clear()
        self._reset_at: np.ndarray | None = None
        self._spiral: ClvSpiral | StadiumSpiral | None = None
        self._fit_point = None
        self._gamma = 0
        self._h_center = self._spiral_floor = 0.0
        self._done = False
        self._lead = None
        if reset_coverage:
            self._observed = None

    # -- helpers ---------------------------------------------------------------------------
    def _opt_state(self) -> str:
        return LOCAL if self._opt.mode == OPT_LOCAL else GLOBAL

    def _emit(self, xy: np.ndarray, state: str) -> Waypoint:
        xy = self.clip(xy)
        if self._lead is not None:
            turn = self._lead.propose(self._last, xy)
            if turn is None:
                lead, self._lead = self._lead, None
                if lead.turned and self._state in (GLOBAL, LOCAL):
                    # The plan's waypoint was computed before the turn, behind the vehicle now:
                    # resume one step along the goal heading and climb again from there.
                    self._queue.clear()
                    xy = self.clip(lead.aligned_step(self._last))
                    self._opt.reset(xy)
            else:
                self._queue.appendleft((xy, state))  # the plan's waypoint, once the turn is made
                xy = self.clip(turn)
        alt = None if self.altitudes is None else self.altitudes.advance(0.0 if self._first else math.hypot(*(xy - self._last)))
        if self.policy.sweeps_observations:  # the footprint of the path (coverage policy), at its altitude
            self._field.add_segment(xy if self._first else self._last, xy, *(() if alt is None else (self.altitudes.footprint(alt),)))
        self._first = False
        if self._lead is not None:
            self._lead.flew(self._last, xy)
        self._last = xy
        self.record.add_waypoint(xy)
        out = xy.copy()
        out.setflags(write=False)
        wp = Waypoint(out, state, self._index, self.map_index, alt)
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
        self._field.commit()  # type: ignore[union-attr]
        self._opt.reset(x)
        self._state = self._opt_state()

    # -- states 1 and 2 ----------------------------------------------------------------------
    def _optimizer_step(self) -> Waypoint | None:
        cfg = self.config
        x = self._opt.x
        for _ in range(cfg.max_steps_per_waypoint):
            prev = self._opt.x.copy()
            x, _ = self._opt.step()
            xc = self.clip(x)
            xc = self.policy.cap_step(self, prev, xc, math.hypot(*(xc - prev)))
            if xc[0] != x[0] or xc[1] != x[1]:
                self._opt.reset(xc)  # the constraint phi in X (or the step cap): restart there
            x = xc
            self._state = self._opt_state()
            if math.hypot(*(x - prev)) < cfg.stall_distance_m or self._opt.iteration >= cfg.max_iter:
                return self._on_stop(x)
            if math.hypot(*(x - self._last)) >= cfg.stall_distance_m:
                return self._emit_towards(x, self._state)
        return self._emit_towards(x, self._state)

    def _on_stop(self, x: np.ndarray) -> Waypoint | None:
        """The optimizer stopped at ``x``: the policy says spiral, jump or finish."""
        decision = self.policy.on_stop(self, x)
        if isinstance(decision, Finish):
            self._done = True
            return None
        if isinstance(decision, Jump):
            return self._jump(np.asarray(decision.target, dtype=float))
        return self._enter_fit(x, decision.fit)

    def _jump(self, target: np.ndarray) -> Waypoint | None:
        """Head straight for ``target``, then climb afresh from there."""
        self._state = GLOBAL
        if math.hypot(*(target - self._last)) < self.config.stall_distance_m:
            self._restart(target)
            return None  # next_waypoint() climbs from here
        self._reset_at = target
        if self.altitudes is not None:  # climb or descend on the way (issue 15)
            self.altitudes.aim(self._surface, target)
        spacing = self.config.waypoint_spacing_m or self.config.spiral_speed
        return self._emit_towards(target, GLOBAL, spacing)

    # -- states 3 and 4 ----------------------------------------------------------------------
    def _enter_fit(self, x: np.ndarray, fit) -> Waypoint:
        """State 3: the least-squares fit at the stop point; its waypoint is the centre."""
        self._fit_point = x.copy()
        self._start_spiral(x, fit)
        self._state = SPIRAL_FIT  # (the climb's footprint is committed when the spiral ends)
        return self._emit(self._spiral.center.copy(), SPIRAL_FIT)  # type: ignore[union-attr]

    def _start_spiral(self, x: np.ndarray, fit=None) -> None:
        fit = self.fit(x) if fit is None else fit
        center = self.clip(fit.center)
        if self.altitudes is not None:  # the spiral's altitude (issue 15)
            self.altitudes.aim(self._surface, center)
        self._spiral = self.policy.spiral(self, fit, center)
        self.record.add_spiral(self._spiral)
        self._gamma = 0
        self._h_center = float(self._surface.value(center))
        self._spiral_floor = self.policy.spiral_floor(self, self._h_center)

    def _spiral_exit(self, p: np.ndarray, gamma: int) -> bool:
        """State 4 -> 1 (SPEC §5): gradient angle, value floor, or the spiral outgrew the map."""
        cfg = self.config
        sp = self._spiral
        g = np.asarray(self._surface.gradient(p), dtype=float)
        v = self.policy.exit_reference(sp, p) - p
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
            self.record.set_gamma(self._gamma)
            p = self.clip(self._spiral.point(self._gamma))  # type: ignore[union-attr]
            self._state = SPIRAL
            if self._spiral_exit(p, self._gamma):
                self._state = GLOBAL
                self._reset_at = p.copy()
                return self._emit(p, SPIRAL)
            if math.hypot(*(p - self._last)) >= self.config.stall_distance_m:
                return self._emit(p, SPIRAL)
        return self._emit(p, SPIRAL)
