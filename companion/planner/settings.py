"""The planner's section of the companion config (``planner:`` in YAML; SPEC §3-5).

Defaults are the thesis's values. ``companion.config`` loads and checks it (unknown keys,
types, the ``range`` / ``choices`` metadata); the method choices come from the registry of
local methods (``companion.planner.methods``), so a method added there is a valid choice here
and an unknown one is refused when the config is loaded, naming the key and the choices.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from companion.planner.methods import hybrid_methods

__all__ = ["PLANNER_METHODS", "PlannerConfig", "REFERENCE_SWATH_M", "SCALED_LENGTHS", "scale_lengths"]

#: The swath the metre defaults below are tuned for: the thesis's 1 m sensor radius (2 m wide).
REFERENCE_SWATH_M = 2.0
#: The planner's fixed lengths (m) that scale with the sensor's swath (issue 19). Not
#: ``adaptive_a0``: eq. 2.13's first step adapts itself (x1.05 per agreeing step), and started
#: 20x larger on the 1 km Topanga raster it oscillated (14 562 waypoints, score stuck at 0.37).
SCALED_LENGTHS = (
    "tol", "second_difference_step", "stall_distance_m", "fit_cell_m", "spiral_speed",
    "spiral_radius_step_m", "waypoint_spacing_m", "max_step_m",
    "coverage_stadium_max_half_length_m", "coverage_transit_horizon_m",
)

PLANNER_METHODS = hybrid_methods()


def _rng(lo: float | None, hi: float | None) -> dict:
    return {"range": (lo, hi)}


def _pos(hi: float | None) -> dict:
    """A value that must be above 0 (0 would fail in the air) and at most ``hi``."""
    return {"range": (0.0, hi), "above_min": True}


@dataclass(frozen=True)
class PlannerConfig:
    """Chapter 2 and §3.3.1 settings (SPEC §3–5)."""

    mode: Literal["coverage", "thesis"] = "coverage"
    method: str = field(default="A+HB", metadata={"choices": PLANNER_METHODS})
    adaptive_local: bool = True
    tol: float = field(default=1e-4, metadata=_rng(0.0, None))
    max_iter: int = field(default=2000, metadata=_rng(1, 1_000_000))
    # Adaptive step (Almeida & Silva, eq. 2.13).
    adaptive_a0: float = field(default=0.5, metadata=_rng(0.0, None))
    adaptive_up: float = field(default=1.05, metadata=_rng(1.0, None))
    adaptive_down: float = field(default=0.8, metadata=_rng(0.0, 1.0))
    # Supervisor second-difference step on a continuous map (SPEC §4); grids use their cell.
    second_difference_step: float = field(default=0.1, metadata=_pos(100.0))
    # Waypoint state machine (SPEC §5).
    stall_distance_m: float = field(default=0.05, metadata=_rng(0.0, None))
    fit_half_width_cells: int = field(default=5, metadata=_rng(1, 1000))
    fit_cell_m: float = field(default=0.1, metadata=_pos(100.0))
    spiral_speed: float = field(default=1.0, metadata=_pos(100.0))  # V_CLV
    spiral_radius_step_m: float = field(default=2.0, metadata=_pos(1000.0))  # Dr
    exit_angle_deg: float = field(default=90.0, metadata=_rng(0.0, 180.0))
    exit_ratio: float = field(default=0.1, metadata=_rng(0.0, 1.0))
    sensor_radius_m: float = field(default=1.0, metadata=_pos(100.0))
    # Waypoint spacing for flight (our choice, not the thesis's): an optimizer jump longer
    # than this is split into evenly spaced waypoints (0 = emit the raw iterates); iterates
    # closer than stall_distance_m to the last waypoint are not emitted.
    waypoint_spacing_m: float = field(default=1.0, metadata=_rng(0.0, None))
    # Optimizer iterations tried per next_waypoint() call before emitting the iterate anyway.
    max_steps_per_waypoint: int = field(default=50, metadata=_rng(1, 100_000))
    # Coverage mode only: an optimizer step longer than this is cut to it (halved further until
    # the residual increases) and the optimizer restarts there (0 = off). The residual map's
    # covered edges are steeper than the map's own peaks, so Table 2.1 steps (tuned to the
    # map's L) could throw an iterate across the map.
    max_step_m: float = field(default=4.0, metadata=_rng(0.0, None))
    # Coverage mode only: a spiral also ends where h < this times the highest residual left
    # among the map's candidate points (0 = only the thesis's exits).
    coverage_exit_ratio: float = field(default=0.15, metadata=_rng(0.0, 1.0))
    # Coverage mode's optimizer (``method`` is the thesis mode's). Trust-region Newton accepts
    # only steps that increase h_res, so the residual's steep covered edges cannot throw it.
    coverage_method: str = field(default="A+TRN", metadata={"choices": PLANNER_METHODS})
    # Coverage mode only: the spiral. "stadium" (default): rings 2 r apart in every direction
    # (the sensor's swath) around a core segment along the fitted major axis, of half-length
    # coverage_stadium_scale * (s1 - s2) (the fitted peak's spreads), at most the cap; "clv":
    # the thesis's elliptic CLV spiral (eq. 3.24, a * b = 1, Dr), whose rings are Dr * a apart
    # along the major axis (gaps) and Dr * b along the minor one (overlap).
    coverage_spiral: Literal["stadium", "clv"] = "stadium"
    coverage_stadium_scale: float = field(default=1.0, metadata=_rng(0.0, None))
    coverage_stadium_max_half_length_m: float = field(default=6.0, metadata=_rng(0.0, None))
    # Coverage mode only: a stop spirals only if the mean coverage on the first ring it would
    # fly (radius 2 r) is at most this (1 = no test); otherwise it jumps. A spiral started
    # against covered ground sweeps it again; 0.15 lets the path that led there cross the ring.
    coverage_spiral_max_covered: float = field(default=0.15, metadata=_rng(0.0, 1.0))
    # Coverage mode only: a jump heads for the candidate with the best residual / (distance +
    # this), i.e. the residual discounted by distance on this scale (m).
    coverage_transit_horizon_m: float = field(default=6.0, metadata=_rng(0.0, None))
    # A replan (``update_map(umap, committed=...)``, issue 12) continues from the last committed
    # waypoint in the direction of travel; each new segment turns by at most this much from the
    # previous one until the path heads for the new plan (180 = no limit).
    replan_max_turn_deg: float = field(default=45.0, metadata=_rng(1.0, 180.0))
    # Issue 19: "swath" (default) multiplies every length of ``SCALED_LENGTHS`` by the sensor's
    # swath over ``REFERENCE_SWATH_M`` (so they read "for a 2 m wide footprint"; a 40 m footprint
    # flies 20 m waypoint spacing, 20 m spiral point steps, an 80 m jump cap); "fixed": metres.
    length_scale: Literal["swath", "fixed"] = "swath"

    def __post_init__(self) -> None:
        for key, value in (("method", self.method), ("coverage_method", self.coverage_method)):
            if value not in PLANNER_METHODS:
                raise ValueError(f"planner.{key}: expected one of {', '.join(PLANNER_METHODS)}, got {value!r}")


def scale_lengths(config: PlannerConfig, swath_m: float) -> PlannerConfig:
    """``config`` with ``SCALED_LENGTHS`` times ``swath_m / REFERENCE_SWATH_M`` (issue 19;
    unchanged for ``length_scale: fixed`` or the reference swath)."""
    if not (swath_m > 0 and swath_m < float("inf")):
        raise ValueError(f"sensor swath must be a positive length, got {swath_m!r}")
    k = swath_m / REFERENCE_SWATH_M
    if config.length_scale == "fixed" or k == 1.0:
        return config
    return dataclasses.replace(config, **{key: getattr(config, key) * k for key in SCALED_LENGTHS})
