"""The thesis's stop policy (§3.3.1, Fig. 3.7, SPEC §5): climb the map, spiral at every stop.

At a stop on a positive value the machine fits (eq. 3.20-3.21) and flies the CLV spiral
(eq. 3.24-3.25, ``spiral_radius_step_m`` apart) around the fitted centre; it is ``done`` on a
zero plateau or on a centre already spiralled on this map (within ``Dr / 2``: the thesis would
circle the same peak forever). The spiral ends on the gradient angle toward the centre or
``h < exit_ratio * h(centre)``. Flown positions do not change the plan.
"""

from __future__ import annotations

import numpy as np

from companion.planner.replan_choice import CLIMB, Replan
from companion.planner.spiral import ClvSpiral
from companion.planner.stop_policy import FINISH, Finish, Spiral

__all__ = ["ThesisPolicy"]


class ThesisPolicy:
    """Fig. 3.7 as the thesis wrote it, on the map itself with ``config.method``."""

    sweeps_observations = False

    def method(self, config) -> str:
        return config.method

    def surface(self, umap, field):
        return umap

    def install(self, umap) -> None:
        pass

    def after_replan(self, machine, x, heading, spiral_ahead) -> Replan:
        return CLIMB  # SPEC §5's rules as written: climb from the replan point, or keep the spiral

    def cap_step(self, machine, prev: np.ndarray, x: np.ndarray, step: float) -> np.ndarray:
        return x

    def on_stop(self, machine, x: np.ndarray) -> Spiral | Finish:
        if not float(machine.umap.value(x)) > 0:
            return FINISH
        fit = machine.fit(x)
        if machine.near_earlier_centre(x) or machine.near_earlier_centre(machine.clip(fit.center)):
            return FINISH
        return Spiral(fit)

    def spiral(self, machine, fit, center: np.ndarray) -> ClvSpiral:
        cfg = machine.config
        return ClvSpiral(center, fit.shape, cfg.spiral_speed, cfg.spiral_radius_step_m)

    def spiral_floor(self, machine, h_center: float) -> float:
        return machine.config.exit_ratio * h_center

    def exit_reference(self, spiral, p: np.ndarray) -> np.ndarray:
        return spiral.center
