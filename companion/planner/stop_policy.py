"""What the Fig. 3.7 machine does where the optimizer stops: the stop-policy contract.

``WaypointGenerator`` runs one state machine (§3.3.1); a policy decides the parts that differ
between planning modes (``PlannerConfig.mode``):

* ``method(config)``: the hybrid method the machine climbs with;
* ``surface(umap, field)``: the map it climbs (the map itself, or the residual map);
* ``sweeps_observations``: whether ``observe``d positions enter the coverage field;
* ``cap_step(machine, prev, x, step)``: the iterate after an optimizer step (a step cap);
* ``on_stop(machine, x)``: a ``Spiral(fit)``, a ``Jump(target)`` or ``FINISH``;
* ``spiral(machine, fit, center)`` and ``spiral_floor(machine, h_center)``: the spiral flown
  and the value below which it ends; ``exit_reference(spiral, p)``: the point the spiral's
  angle exit measures toward;
* ``install(umap)``: per-map state (a new map);
* ``after_replan(machine, x, heading, spiral_ahead)``: right after a new map with a committed
  path, at ``x`` flying along ``heading``: a ``replan_choice.Replan`` (climb, keep the spiral
  whose next points are ``spiral_ahead`` (m, 2) or None, or fly a turn-limited jump path).

``machine`` is the generator, read through ``config``, ``footprint``, ``umap``, ``surface``,
``field``, ``last_xy``, ``clip(x)``, ``fit(x)`` and ``near_earlier_centre(x)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = ["StopPolicy", "Spiral", "Jump", "Finish", "FINISH"]


@dataclass(frozen=True)
class Spiral:
    """Fit and spiral at the stop point (states 3 and 4) with this quadratic fit."""

    fit: Any


@dataclass(frozen=True)
class Jump:
    """Head straight for ``target`` (north, east), then climb afresh from there."""

    target: np.ndarray


@dataclass(frozen=True)
class Finish:
    """Nothing left to do on this map: the generator is ``done``."""


FINISH = Finish()


class StopPolicy(Protocol):
    """The mode-specific decisions of the waypoint state machine (module docstring)."""

    sweeps_observations: bool

    def method(self, config) -> str: ...

    def surface(self, umap, field): ...

    def install(self, umap) -> None: ...

    def after_replan(self, machine, x: np.ndarray, heading: np.ndarray, spiral_ahead: np.ndarray | None) -> Any: ...

    def cap_step(self, machine, prev: np.ndarray, x: np.ndarray, step: float) -> np.ndarray: ...

    def on_stop(self, machine, x: np.ndarray) -> Spiral | Jump | Finish: ...

    def spiral(self, machine, fit, center: np.ndarray): ...

    def spiral_floor(self, machine, h_center: float) -> float: ...

    def exit_reference(self, spiral, p: np.ndarray) -> np.ndarray: ...
