"""What the waypoint generator planned, per map: the waypoints of each map's union (eq. 1.2,
with eq. 1.4's first point), and the spirals flown with the last ``gamma`` reached."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PlanRecord", "Waypoint"]


@dataclass(frozen=True)
class Waypoint:
    """One waypoint: ``xy`` (north, east) m (a read-only array), the state that produced it,
    its running ``index``, the ``map_index`` of the map it was planned on (0 = the first) and
    its planned ``altitude_m`` above the ground (None: the mission's; issue 15, per peak)."""

    xy: np.ndarray
    state: str
    index: int
    map_index: int
    altitude_m: float | None = None


class PlanRecord:
    """Per-map lists; map ``-1`` (the default ``None``) is the current one."""

    def __init__(self):
        self.waypoints: list[list[np.ndarray]] = []
        self.spiral_list: list[list[list]] = []  # per map: [spiral, last gamma flown]

    def new_map(self) -> None:
        self.waypoints.append([])
        self.spiral_list.append([])

    @property
    def num_maps(self) -> int:
        return len(self.waypoints)

    def add_waypoint(self, xy: np.ndarray) -> None:
        self.waypoints[-1].append(np.array(xy, dtype=float))

    def add_spiral(self, spiral, gamma: int = 0) -> None:
        self.spiral_list[-1].append([spiral, gamma])

    def set_gamma(self, gamma: int) -> None:
        self.spiral_list[-1][-1][1] = gamma

    def covered_waypoints(self, map_index: int | None = None) -> np.ndarray:
        return np.array(self.waypoints[-1 if map_index is None else map_index]).reshape(-1, 2)

    def spiral_centres(self, map_index: int | None = None) -> np.ndarray:
        sp = self.spiral_list[-1 if map_index is None else map_index]
        return np.array([s.center for s, _ in sp]).reshape(-1, 2)

    def spirals(self, map_index: int | None = None) -> list[tuple]:
        return [(s, g) for s, g in self.spiral_list[-1 if map_index is None else map_index]]
