"""The coverage stop policy for a sensor whose passes compound (issue 15; ``looks: passes``).

With ``looks: passes`` the residual after a pass of detection probability ``p`` is
``h (1 - p)``, not 0 (``companion.planner.residual``). ``CoveragePolicy`` spirals only on
mostly unseen ground (``c < 1/2``, away from earlier centres) and jumps only to unseen
candidates, so it never flies a second pass on purpose. ``RevisitPolicy`` adds one decision
where the climb stops on ground already seen: **choice** — spiral there again (a new pass:
the residual's rings, the spiral floor as usual) when the residual at the stop per metre of
the transit horizon ``T`` is at least the best jump's, ``h_res(x) / T >= h_res(c) / (d(c) +
T)`` (the candidate ``c`` the jump would take, ``d`` its distance: a revisit pays where the
residual times the detection gain per metre does, the gain ``p`` being the same), at least
``coverage_exit_ratio`` of the best candidate's residual, and at most ``MAX_PASSES`` spirals
per centre. Elsewhere it is ``CoveragePolicy``.
"""

from __future__ import annotations

import math

import numpy as np

from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.stop_policy import FINISH, Finish, Jump, Spiral

__all__ = ["RevisitPolicy", "MAX_PASSES"]

MAX_PASSES = 3  # spirals at most per centre (within Dr/2) on one map


class RevisitPolicy(CoveragePolicy):
    """``CoveragePolicy`` that also flies another pass where it pays (module docstring)."""

    def passes_at(self, machine, x: np.ndarray) -> int:
        """Spirals of this map centred within ``Dr / 2`` of ``x``."""
        limit = 0.5 * machine.config.spiral_radius_step_m
        return sum(math.hypot(*(x - c)) < limit for c in machine.spiral_centres())

    def on_stop(self, machine, x: np.ndarray) -> Spiral | Jump | Finish:
        cfg = machine.config
        seen = float(self.seen_field(machine).evaluate(x)) >= 0.5 or machine.near_earlier_centre(x)
        h_x = float(machine.surface.value(x))
        if not seen or h_x <= 0:
            return super().on_stop(machine, x)
        best = self.best_candidate(machine, commit=True)
        T = max(cfg.coverage_transit_horizon_m, 1e-9)
        if best is None:
            return FINISH
        jump_rate = best[2] / (math.hypot(*(best[1] - x)) + T)
        if h_x / T >= jump_rate and h_x >= cfg.coverage_exit_ratio * best[3]:
            fit = machine.fit(x)
            if self.passes_at(machine, machine.clip(fit.center)) < MAX_PASSES:
                return Spiral(fit)
        self.candidates.consume(best[0])  # type: ignore[union-attr]
        return Jump(best[1])
