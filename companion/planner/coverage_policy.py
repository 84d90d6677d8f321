"""The coverage stop policy (our choice, issue 4; SPEC §5 leaves it open).

The machine runs with ``coverage_method`` (default A+TRN) on ``ResidualMap(map, coverage)``:
the emitted path (and ``observe``d positions) is swept with the sensor footprint into a
coverage field, committed whenever the optimizer restarts (after a spiral, a jump, a new map),
so a climb never sees its own footprint. At a stop the machine spirals only if the point is
mostly uncovered (``c < 1/2``), neither it nor its fitted centre is within ``Dr/2`` of an
earlier centre on this map, the first ring a spiral there would fly (one swath, ``2 r``, out)
is at most ``coverage_spiral_max_covered`` covered, and its residual is at least
``max(exit_ratio, coverage_exit_ratio)`` times the best residual among the map's candidate
points (``peaks.Candidates``); otherwise it *jumps*: straight to the candidate with the best
``residual / (distance + T)``, ``T = coverage_transit_horizon_m`` (each candidate is headed
for once), then a fresh climb. It is done when no candidate has residual left.

The spiral is ``spiral.StadiumSpiral`` (``coverage_spiral: stadium``): rings a swath apart in
every direction (no gaps, no overlap) around a core segment along the fitted major axis,
half-length ``s1 - s2`` from the fitted curvatures; its angle exit measures toward the nearest
core point, and it also ends where ``h < coverage_exit_ratio *`` the best candidate's
residual. An optimizer step longer than ``max_step_m`` is cut to it, halved until the residual
increases, and the optimizer restarts there: the residual's covered edges are stiffer than the
map's ``L``, and Table 2.1 steps would bounce off them.
"""

from __future__ import annotations

import math

import numpy as np

from companion.planner.peaks import Candidates
from companion.planner.replan_choice import CLIMB, HORIZON_SWATHS, Replan, choose
from companion.planner.replan_strategies import ergodic_sequence, greedy_sequence, local_grid
from companion.planner.residual import ResidualMap
from companion.planner.seen import SEEN_MODES, SeenShare
from companion.planner.spiral import ClvSpiral, StadiumSpiral
from companion.planner.stop_policy import FINISH, Finish, Jump, Spiral
from companion.sensor import effective_width

__all__ = ["CoveragePolicy", "REPLAN_GRID", "RING_SPACINGS"]

REPLAN_GRID = 16  # nodes a side of the residual sampling a replan picks far jump targets from
GREEDY_DEPTH = 6  # waypoints of the replan's greedy sequence (0: none)
GREEDY_REACH_SWATHS = 2.0  # how far (swaths) the greedy sequence looks for its next sample
GREEDY_SPACING_SWATHS = 0.5  # the spacing (swaths) of the residual samples it looks at
# The length (swaths) of the replan's ergodic spread (0: none). Off: measured over seeds 1-8,
# 20-25 and 30-37 of `companion bench updates --offline` it changed no window's outcome
# beyond noise (README "Map updates"), and it costs 0.3 ms of the replan's CPU time.
SPREAD_SWATHS = 0.0
# Issue 15, the spiral's ring spacing: "swath" (the footprint's geometric width: no gaps, no
# overlap) or "sweep" (search theory's effective sweep width W = integral of the lateral
# detection profile, ``sensor.effective_width``: narrower than the swath where p < 1).
RING_SPACINGS = ("swath", "sweep")
# Issue 15, the "seen" tests (``c < 1/2``, the first ring's coverage, the candidates'): on the
# detection probability itself ("absolute", the default) or on the share of one best look
# ("share", ``planner.seen``; measured: it does not pay, README "Sensor models").


class CoveragePolicy:
    """Climb the residual map; spiral where uncovered, else jump to the best candidate."""

    sweeps_observations = True

    def __init__(self, ring_spacing: str = "swath", seen: str = "absolute"):
        if ring_spacing not in RING_SPACINGS:
            raise ValueError(f"ring_spacing must be one of {', '.join(RING_SPACINGS)}, got {ring_spacing!r}")
        if seen not in SEEN_MODES:
            raise ValueError(f"seen must be one of {', '.join(SEEN_MODES)}, got {seen!r}")
        self.candidates: Candidates | None = None
        self.ring_spacing = ring_spacing
        self.seen = seen
        self._seen_view: SeenShare | None = None

    def seen_field(self, machine):
        """The coverage the "seen" tests read: ``SeenShare`` (``seen: share``, the share of one
        best look) or the field itself (``absolute``)."""
        if self.seen == "absolute":
            return machine.field
        if self._seen_view is None or self._seen_view.field is not machine.field:
            self._seen_view = SeenShare(machine.field)
        return self._seen_view

    def method(self, config) -> str:
        return config.coverage_method

    def surface(self, umap, field) -> ResidualMap:
        return ResidualMap(umap, field)

    def install(self, umap) -> None:
        self.candidates = Candidates(umap)

    def after_replan(self, machine, x: np.ndarray, heading: np.ndarray, spiral_ahead) -> Replan:
        """Climb, keep the spiral, jump or fly a greedy sequence (``replan_choice.choose``); the
        far jump targets are the uncovered nodes of a ``REPLAN_GRID``-square sampling of the
        residual with the best ``residual / (distance + T)`` (cheap at a replan: the map's
        candidate points are computed later, at the first stop, as before). The greedy
        sequence (``replan_strategies.greedy_sequence``) looks at the residual sampled every
        ``GREEDY_SPACING_SWATHS`` swaths around ``x``, in the same evaluation as that grid."""
        cfg = machine.config
        b = machine.umap.bounds
        north, east = np.linspace(b[0], b[1], REPLAN_GRID), np.linspace(b[2], b[3], REPLAN_GRID)
        nn, ee = np.meshgrid(north, east, indexing="ij")
        pts = np.stack([nn.ravel(), ee.ravel()], axis=1)
        step = cfg.waypoint_spacing_m or cfg.spiral_speed
        swath, max_turn = machine.footprint.swath, math.radians(cfg.replan_max_turn_deg)
        near = local_grid(x, b, GREEDY_DEPTH * step + GREEDY_REACH_SWATHS * swath, GREEDY_SPACING_SWATHS * swath) \
            if GREEDY_DEPTH > 0 else np.zeros((0, 2))
        both = np.asarray(machine.surface.value(np.vstack([pts, near])), dtype=float)  # one evaluation
        vals, near_vals = both[: len(pts)], both[len(pts) :]
        ok = (np.asarray(self.seen_field(machine).evaluate(pts), dtype=float) < 0.5) & (vals > 0)
        if not np.any(ok):
            return CLIMB
        score = np.where(ok, vals / (np.hypot(*(pts - x).T) + cfg.coverage_transit_horizon_m), -np.inf)
        order = np.argsort(-score, kind="stable")[: int(ok.sum())]
        sequences = {}
        if GREEDY_DEPTH > 0:
            sequences["greedy"] = greedy_sequence(x, heading, near, near_vals, b, radius=0.5 * swath,
                                                  reach=GREEDY_REACH_SWATHS * swath, max_turn=max_turn, step=step,
                                                  depth=GREEDY_DEPTH)
        if SPREAD_SWATHS > 0:
            sequences["spread"] = ergodic_sequence(x, heading, north, east, vals.reshape(nn.shape), b,
                                                   max_turn=max_turn, step=step, length=SPREAD_SWATHS * swath)
        return choose(machine.surface, x, heading, swath=swath, horizon=HORIZON_SWATHS * swath, max_turn=max_turn,
                      step=step, spacing=step, climb_length=max(cfg.max_step_m, step), candidates=pts[order],
                      h_best=float(vals[ok].max()), spiral_ahead=spiral_ahead, sequences=sequences)

    # -- the step cap ------------------------------------------------------------------------
    def cap_step(self, machine, prev: np.ndarray, x: np.ndarray, step: float) -> np.ndarray:
        """From ``prev`` toward ``x``: the longest of ``max_step_m``, its half, quarter, ... that
        increases the residual (down to the stall distance, which then ends the climb)."""
        cfg = machine.config
        if not (cfg.max_step_m > 0 and step > cfg.max_step_m):
            return x
        direction = (x - prev) / step
        h0 = float(machine.surface.value(prev))
        t = cfg.max_step_m
        while t > cfg.stall_distance_m:
            cand = machine.clip(prev + direction * t)
            if float(machine.surface.value(cand)) > h0:
                return cand
            t *= 0.5
        return machine.clip(prev + direction * t)

    # -- the stop ------------------------------------------------------------------------------
    def covered_around(self, machine, x: np.ndarray) -> float:
        """Mean coverage at 16 points of the circle one swath (``2 r``) around ``x`` (the first
        ring a spiral there would fly); points outside the bounds count as covered."""
        ang = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
        pts = x + machine.footprint.swath * np.stack([np.cos(ang), np.sin(ang)], -1)
        b = machine.umap.bounds
        inside = (pts[:, 0] >= b[0]) & (pts[:, 0] <= b[1]) & (pts[:, 1] >= b[2]) & (pts[:, 1] <= b[3])
        cov = np.where(inside, np.minimum(np.asarray(self.seen_field(machine).evaluate(pts), dtype=float), 1.0), 1.0)
        return float(cov.mean())

    def best_candidate(self, machine, commit: bool = True):
        """``peaks.Candidates.best`` from the last waypoint (after a commit if asked)."""
        if commit:
            machine.field.commit()
        return self.candidates.best(  # type: ignore[union-attr]
            machine.surface, self.seen_field(machine), machine.last_xy, machine.config.coverage_transit_horizon_m
        )

    def on_stop(self, machine, x: np.ndarray) -> Spiral | Jump | Finish:
        cfg = machine.config
        fit = None
        if float(self.seen_field(machine).evaluate(x)) < 0.5 and float(machine.surface.value(x)) > 0:
            fit = machine.fit(x)
            if machine.near_earlier_centre(x) or machine.near_earlier_centre(machine.clip(fit.center)):
                fit = None
            elif self.covered_around(machine, machine.clip(fit.center)) > cfg.coverage_spiral_max_covered:
                fit = None
        if fit is not None:
            best = self.best_candidate(machine, commit=False)
            ratio = max(cfg.exit_ratio, cfg.coverage_exit_ratio)
            if best is None or float(machine.surface.value(x)) >= ratio * best[3]:
                return Spiral(fit)
        best = self.best_candidate(machine, commit=True)
        if best is None:
            return FINISH
        self.candidates.consume(best[0])  # type: ignore[union-attr]
        return Jump(best[1])

    # -- the spiral ----------------------------------------------------------------------------
    def spiral(self, machine, fit, center: np.ndarray):
        cfg = machine.config
        if cfg.coverage_spiral == "stadium":
            # rings a swath apart everywhere: no gaps and no overlap
            half = self._stadium_half_length(machine, fit, center)
            fp = machine.footprint if machine.altitudes is None else machine.altitudes.planned_footprint()
            spacing = fp.swath if self.ring_spacing == "swath" else effective_width(fp)
            return StadiumSpiral(center, fit.shape, half, cfg.spiral_speed, spacing)  # rings a swath (or W) apart
        return ClvSpiral(center, fit.shape, cfg.spiral_speed, cfg.spiral_radius_step_m)

    def _stadium_half_length(self, machine, fit, center: np.ndarray) -> float:
        """The core half-length: ``s1 - s2``, the difference of the fitted peak's spreads along
        its axes (a Gaussian peak ``f (1 - x^2 / (2 s^2))`` has curvature ``f / (2 s^2)``), so
        the ring at distance ``s2`` follows the ``s1 x s2`` contour; 0 for a round peak or a
        failed fit, capped."""
        cfg = machine.config
        if not fit.shape.elliptic:
            return 0.0
        lam = np.linalg.eigvalsh(-0.5 * (fit.Q + fit.Q.T))
        f = float(machine.surface.value(center))
        if not (lam[0] > 0 and f > 0):
            return 0.0
        s1, s2 = math.sqrt(f / (2.0 * lam[0])), math.sqrt(f / (2.0 * lam[1]))
        return min(cfg.coverage_stadium_scale * (s1 - s2), cfg.coverage_stadium_max_half_length_m)

    def spiral_floor(self, machine, h_center: float) -> float:
        cfg = machine.config
        floor = cfg.exit_ratio * h_center
        if cfg.coverage_exit_ratio > 0:
            best = self.best_candidate(machine, commit=False)
            if best is not None:
                floor = max(floor, cfg.coverage_exit_ratio * best[3])
        return floor

    def exit_reference(self, spiral, p: np.ndarray) -> np.ndarray:
        return spiral.core_point(p)
