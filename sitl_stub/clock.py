"""Pacing of simulation time against the wall clock: real time, ``--speed N``, as fast as
possible (``speed = inf``), and the lockstep rule.

The simulation never reads the wall clock to compute physics; the clock only decides how long
the server sleeps between events.  ``delay(sim_t)`` is synchronous and cheap (it is asked at
every event): it returns the seconds to sleep, ``0.0`` when the loop should merely yield to
the event loop (so datagrams get read), or ``None`` when the loop may keep computing.
Falling behind by more than ``max_lag_s`` re-bases the clock instead of bursting to catch up.

Lockstep (``Lockstep``): after a pose is published while an offboard stream is alive, the
simulation waits, at most ``timeout_s`` of wall time, for the next setpoint before advancing;
the speed factor still caps the pace (``--speed inf --lockstep``: as fast as the client answers).
"""

from __future__ import annotations

import asyncio
import math
import time

__all__ = ["SimClock", "Lockstep"]


class SimClock:
    """Maps simulation seconds to wall seconds at ``speed`` x real time."""

    def __init__(self, speed: float = 1.0, yield_every_s: float = 0.002, max_lag_s: float = 0.25,
                 now=time.perf_counter):
        if not (speed > 0.0):
            raise ValueError(f"speed must be positive (or inf), got {speed!r}")
        self.speed = speed
        self.unlimited = math.isinf(speed)
        self.yield_every_s = yield_every_s
        self.max_lag_s = max_lag_s
        self._now = now
        self._wall0 = now()
        self._sim0 = 0.0
        self._last_yield = self._wall0

    def rebase(self, sim_t: float) -> None:
        """Make ``sim_t`` correspond to now (after a pause such as a lockstep wait)."""
        self._wall0 = self._now()
        self._sim0 = sim_t

    def delay(self, sim_t: float) -> float | None:
        """Seconds to sleep before simulating past ``sim_t``; 0.0 = just yield; None = go on."""
        now = self._now()
        if not self.unlimited:
            ahead = self._wall0 + (sim_t - self._sim0) / self.speed - now
            if ahead > 0.0005:
                self._last_yield = now + ahead
                return ahead
            if ahead < -self.max_lag_s:
                self._wall0 = now
                self._sim0 = sim_t
        if now - self._last_yield >= self.yield_every_s:
            self._last_yield = now
            return 0.0
        return None

    def mark_yielded(self) -> None:
        """The loop yielded for another reason (e.g. a lockstep wait)."""
        self._last_yield = self._now()


class Lockstep:
    """Wait for the next setpoint after each published pose (bounded in wall time)."""

    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self._waiter: asyncio.Future | None = None
        self.waits = 0
        self.timeouts = 0
        self.wait_time_s = 0.0

    def notify(self) -> None:
        """A setpoint was accepted: release a pending wait."""
        w = self._waiter
        if w is not None and not w.done():
            w.set_result(None)

    async def wait(self) -> bool:
        """Wait for ``notify``; False on timeout."""
        loop = asyncio.get_running_loop()
        self._waiter = fut = loop.create_future()
        handle = loop.call_later(self.timeout_s, _expire, fut)
        t0 = time.perf_counter()
        try:
            ok = await fut
        finally:
            handle.cancel()
            self._waiter = None
        self.waits += 1
        self.wait_time_s += time.perf_counter() - t0
        if ok is False:
            self.timeouts += 1
            return False
        return True


def _expire(fut: asyncio.Future) -> None:
    if not fut.done():
        fut.set_result(False)
