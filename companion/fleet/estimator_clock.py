"""The clock of one estimator fed by a whole fleet (issue 18): ``companion map-publish
--estimator`` with one ``--flight-log`` per member.

Each member's positions carry that member's own vehicle time (its autopilot's
``time_boot_ms``); the members' clocks are not one clock (each stub or PX4 boots on its own).
The fleet estimator's clock is **the slowest live member's time**: an observation stamped ``t``
by its member is released to the estimator once every member that holds the clock has
reported a time >= ``t``, and the released observations go in time order, so a period is
closed (a map published) on the slowest member's time and a faster member's footprints wait
for it. A member holds the clock while its log gives data (no new data for ``hold_s``
seconds: it has landed, stopped or lost its link, and no longer holds it) and, before its
first data, for ``hold_s`` seconds from the start (a member that never starts does not stop
the others). An observation older than what was already released (a member that joined late
or came back) is released at once: it is swept into the period under way, nothing is lost.

Pure bookkeeping: the wall time (``now``) enters as an argument.
"""

from __future__ import annotations

import heapq
import math

__all__ = ["FleetClock"]


class FleetClock:
    """Merge the members' observations ``(t, north, east)`` into one stream (module docstring)."""

    def __init__(self, members, hold_s: float, now: float) -> None:
        self.members = list(members)
        self.hold_s = float(hold_s)
        self.t_start = float(now)
        self._latest = {m: -math.inf for m in self.members}  # each member's newest vehicle time
        self._last_data = {m: None for m in self.members}  # wall time of its newest data
        self._queue: list[tuple[float, int, int, float, float]] = []
        self._n = 0  # arrival order: equal times keep it
        self.released_t = -math.inf

    def add(self, member, observations, now: float) -> None:
        """``member``'s new observations ``[(t, north, east), ...]`` (its own clock) read at ``now``."""
        if not observations:
            return
        self._last_data[member] = float(now)
        for t, north, east in observations:
            self._latest[member] = max(self._latest[member], float(t))
            heapq.heappush(self._queue, (float(t), self._n, member, float(north), float(east)))
            self._n += 1

    def holds(self, member, now: float) -> bool:
        """Whether ``member`` holds the fleet clock at wall time ``now``."""
        seen = self._last_data[member]
        return (now - self.t_start if seen is None else now - seen) <= self.hold_s

    def clock(self, now: float) -> float:
        """The fleet clock: the slowest holding member's time (``inf`` when none holds it)."""
        held = [self._latest[m] for m in self.members if self.holds(m, now)]
        return min(held) if held else math.inf

    def release(self, now: float) -> list[tuple[float, int, float, float]]:
        """The observations ``(t, member, north, east)`` the clock has reached, in time order."""
        limit, out = self.clock(now), []
        while self._queue and self._queue[0][0] <= limit:
            t, _, m, north, east = heapq.heappop(self._queue)
            out.append((t, m, north, east))
            self.released_t = max(self.released_t, t)
        return out

    def flush(self) -> list[tuple[float, int, float, float]]:
        """Everything still queued, in time order (at the end)."""
        return self.release(math.inf) if self._queue else []
