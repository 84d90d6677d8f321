"""A replan that respects the flight (issue 12 item 2): a turn-limited lead-in.

After a new map the plan continues from the last committed waypoint (one the follower
already has) in the direction of travel. The direction to the new plan's first waypoint, seen
from there, is the goal heading, fixed for the whole lead-in: while it lies more than
``max_turn`` off the current heading, the lead-in flies a waypoint ``step`` metres ahead on a
heading turned by ``max_turn`` toward it, so no two consecutive segments meet at more than
``max_turn``; once within ``max_turn`` the lead-in is over. The goal heading is fixed because
the plan's next waypoint is typically a step or two away: re-aimed at it after every turned
waypoint, the lead-in would chase a point inside its own turning circle and fly loops. So a
reversal is at most a U-turn of ``ceil(180 / max_turn)`` waypoints. Pure numerics.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["LeadIn", "turn_angle", "committed_points", "travel_direction"]


def turn_angle(u: np.ndarray, v: np.ndarray) -> float:
    """The angle (rad, in [0, pi]) between directions ``u`` and ``v`` (0 if either is zero)."""
    nu, nv = math.hypot(u[0], u[1]), math.hypot(v[0], v[1])
    if nu == 0.0 or nv == 0.0:
        return 0.0
    c = (u[0] * v[0] + u[1] * v[1]) / (nu * nv)
    return math.acos(max(-1.0, min(1.0, c)))


def committed_points(committed) -> np.ndarray | None:
    """The committed waypoints as an (n, 2) array (None when there are none); refuses NaN."""
    if committed is None:
        return None
    pts = np.asarray(committed, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(pts)):
        raise ValueError("committed waypoints must be finite (north, east) pairs")
    return pts if len(pts) else None


def travel_direction(committed: np.ndarray, flown) -> np.ndarray | None:
    """The direction of travel at the last committed point: its last non-zero segment, with
    the waypoints ``flown`` before it (oldest first) when fewer than two are committed."""
    seq = [np.asarray(p, dtype=float) for p in flown[-2:]] + list(committed) if len(committed) < 2 else list(committed)
    for a, b in zip(reversed(seq[:-1]), reversed(seq[1:])):
        d = b - a
        if math.hypot(d[0], d[1]) > 1e-9:
            return d
    return None


class LeadIn:
    """Turn from ``heading`` (north, east; any length > 0) toward the plan by at most
    ``max_turn`` (rad) per waypoint, ``step`` m apart."""

    def __init__(self, heading, max_turn: float, step: float):
        h = np.asarray(heading, dtype=float).reshape(2)
        n = math.hypot(h[0], h[1])
        if not (n > 0 and 0 < max_turn <= math.pi and step > 0):
            raise ValueError(f"lead-in needs a heading, 0 < max_turn <= pi and step > 0, got {heading}, {max_turn}, {step}")
        self.heading = h / n
        self.max_turn = float(max_turn)
        self.step = float(step)
        self.remaining = int(math.ceil(math.pi / self.max_turn - 1e-9)) + 2
        self.goal: np.ndarray | None = None  # the goal heading, set by the first proposal
        self.turned = 0  # waypoints turned so far
        self.active = True

    def propose(self, last: np.ndarray, target: np.ndarray) -> np.ndarray | None:
        """The waypoint to fly from ``last`` instead of ``target``, or None (fly ``target``;
        the lead-in is then over)."""
        if not self.active:
            return None
        if self.goal is None:
            self.goal = np.asarray(target, dtype=float) - last
        d = self.goal
        if self.remaining <= 0 or turn_angle(self.heading, d) <= self.max_turn * (1.0 - 1e-9):
            self.active = False
            return None
        cross = self.heading[0] * d[1] - self.heading[1] * d[0]
        a = self.max_turn if cross >= 0 else -self.max_turn
        c, s = math.cos(a), math.sin(a)
        h = np.array([c * self.heading[0] - s * self.heading[1], s * self.heading[0] + c * self.heading[1]])
        self.remaining -= 1
        self.turned += 1
        return last + self.step * h

    def aligned_step(self, last: np.ndarray) -> np.ndarray:
        """``last`` + one step along the goal heading (where the plan resumes after a turn)."""
        g = self.goal if self.goal is not None else self.heading
        return last + self.step * g / math.hypot(g[0], g[1])

    def flew(self, last: np.ndarray, new: np.ndarray) -> None:
        """A waypoint was emitted from ``last`` to ``new``: it sets the heading."""
        d = np.asarray(new, dtype=float) - last
        n = math.hypot(d[0], d[1])
        if n > 0:
            self.heading = d / n
