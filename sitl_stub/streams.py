"""Telemetry stream schedule in simulation time: one period per stream, on a grid from t = 0.

A stream of period ``P`` is due at ``P, 2P, 3P, ...`` (the first message at t = 0); the server
publishes it at the first physics step at or after that time, so the long-run rate is exact and
the jitter is below one physics step.  Streams of equal rate stay in phase (a changed period
restarts on the grid), so e.g. ATTITUDE_QUATERNION and LOCAL_POSITION_NED share
``time_boot_ms``.  Period 0 = off.

Lockstep pose streams (``lockstep``): of the candidate pose streams (LOCAL_POSITION_NED,
ODOMETRY), the ones a client asked for (``set_interval``, i.e. SET_MESSAGE_INTERVAL); none
asked: the first candidate. ODOMETRY at PX4's 30 Hz alongside a 50 Hz LOCAL_POSITION_NED thus
costs a lockstep client nothing unless it ticks on ODOMETRY and said so.
"""

from __future__ import annotations

import math

__all__ = ["StreamSchedule"]


class StreamSchedule:
    """Periods (s) and next due times (s) of named streams."""

    def __init__(self, rates_hz: dict, lockstep_candidates: tuple = ()):
        self.default = {n: (1.0 / r if r > 0 else 0.0) for n, r in rates_hz.items()}
        self.interval = dict(self.default)
        self.next_due = {n: 0.0 for n in rates_hz}
        self.sent = {n: 0 for n in rates_hz}
        self._order = list(rates_hz)
        self._active = [(n, self.interval[n]) for n in self._order if self.interval[n] > 0.0]
        self._candidates = tuple(lockstep_candidates)
        self._requested: set = set()
        self.lockstep = frozenset(self._candidates[:1])
        self._next = self._earliest()     # the earliest next_due of the active streams

    def set_interval(self, name: str, interval_s: float, now: float) -> None:
        """New period for ``name`` (0 = off), next message on the period's grid after ``now``."""
        self.interval[name] = interval_s
        if interval_s > 0:
            self.next_due[name] = (math.floor(now / interval_s + 1e-9) + 1) * interval_s
        if name in self._candidates:
            (self._requested.add if interval_s > 0 else self._requested.discard)(name)
            self.lockstep = frozenset(self._requested or self._candidates[:1])
        self._active = [(n, self.interval[n]) for n in self._order if self.interval[n] > 0.0]
        self._next = self._earliest()

    def _earliest(self) -> float:
        nd = self.next_due
        return min((nd[n] for n, _ in self._active), default=math.inf)

    def next_time(self, horizon: float) -> float:
        """Earliest due time of an active stream, or ``horizon`` if later."""
        t = self._next
        return t if t < horizon else horizon

    def due(self, t: float) -> list:
        """Names due at ``t`` (in declaration order); advances their next due time."""
        if self._next > t + 1e-9:        # nothing due: no pass over the streams
            return []
        out = []
        nd = self.next_due
        earliest = math.inf
        for name, interval in self._active:
            nxt = nd[name]
            if nxt <= t + 1e-9:
                due = nxt + interval
                nxt = nd[name] = due if due > t else t + interval
                self.sent[name] += 1
                out.append(name)
            if nxt < earliest:
                earliest = nxt
        self._next = earliest
        return out
