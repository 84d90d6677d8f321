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

A slow tick (issue 13): when a wait times out in OFFBOARD, the server paces the simulation at
real time (``SimClock.real_time(True, t)``, at most ``speed``) until setpoints come back. The
offboard-loss timer (COM_OF_LOSS_T, simulation time) then counts wall time, the clock of the
lockstep release: a client that stalls for 0.5 s of wall time at 50x loses 0.5 s of vehicle time
(what a real vehicle would), not 25 s, and no failsafe; one that stays silent for COM_OF_LOSS_T
of wall time still gets it. ``real_time_spells`` and ``real_time_s`` (vehicle seconds flown so)
count the stalls.
"""

from __future__ import annotations

import asyncio
import collections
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
        self._full_speed = speed
        self._slowed = False
        self._slow_since = self._slow_from_real = 0.0
        self.real_time_spells = 0
        self.real_time_s = 0.0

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

    def real_time(self, on: bool, sim_t: float) -> None:
        """Pace at real time (``on``; never faster than ``speed``) or at ``speed`` again, from
        ``sim_t``; cheap when nothing changes (called at every event)."""
        if on == self._slowed:
            if on:
                self.real_time_s = self._slow_from_real + (sim_t - self._slow_since)
            return
        self._slowed = on
        if on:
            self.real_time_spells += 1
            self._slow_since, self._slow_from_real = sim_t, self.real_time_s
            self.speed = min(self._full_speed, 1.0)
        else:
            self.speed = self._full_speed
        self.unlimited = math.isinf(self.speed)
        self.rebase(sim_t)

    def mark_yielded(self) -> None:
        """The loop yielded for another reason (e.g. a lockstep wait)."""
        self._last_yield = self._now()


class Lockstep:
    """Wait for the next setpoint after each published pose (bounded in wall time)."""

    # A client is taken to stamp its setpoints with the pose they answer (as the companion
    # does) once this many setpoints in a row carried the stamp of a pose we published.
    STAMPED_STREAK = 5
    TOLERANCE_MS = 1

    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self._waiter: asyncio.Future | None = None
        self._expect_ms: int | None = None
        self._published: collections.deque[int] = collections.deque(maxlen=128)
        self._streak = 0
        self.last_stamp_ms: int | None = None
        self._blocking = self._released = False
        self.waits = 0
        self.timeouts = 0
        self.stale = 0
        self.wait_time_s = 0.0

    def counters(self) -> dict:
        """``lockstep_waits``, ``lockstep_timeouts`` (waits released by the wall clock) and
        ``lockstep_stale`` (setpoints answering an older pose)."""
        return {"lockstep_waits": self.waits, "lockstep_timeouts": self.timeouts,
                "lockstep_stale": self.stale}

    def published(self, stamp_ms: int) -> None:
        """A pose stamped ``stamp_ms`` (its ``time_boot_ms``) went out."""
        self._published.append(stamp_ms)

    def _ours(self, stamp_ms: int) -> bool:
        tol = self.TOLERANCE_MS
        return any(abs(stamp_ms - p) <= tol for p in reversed(self._published))

    def notify(self, stamp_ms: int | None = None) -> None:
        """A setpoint was accepted: release a pending wait, unless it answers an older pose.

        When the client stamps its setpoints with the ``time_boot_ms`` of the pose they answer
        (the companion does; detected from a streak of such stamps), only the answer to the
        awaited pose releases the wait: a setpoint still in flight for an earlier pose, or a
        duplicate, would otherwise leave the simulation a tick ahead of the client for the rest
        of the flight. A client stamping with its own clock (MAVSDK) releases any wait.
        """
        self.last_stamp_ms = stamp_ms
        if stamp_ms is not None and stamp_ms > 0 and self._ours(stamp_ms):
            self._streak += 1
        else:
            self._streak = 0
        w = self._waiter
        if (w is None or w.done()) and not self._blocking:
            return
        expect = self._expect_ms
        if (self._streak >= self.STAMPED_STREAK and expect is not None
                and stamp_ms < expect - self.TOLERANCE_MS):
            self.stale += 1
            return
        if self._blocking:
            self._released = True
        else:
            w.set_result(None)

    def answered(self, stamp_ms: int) -> bool:
        """The last setpoint carried the stamp of the pose stamped ``stamp_ms``."""
        last = self.last_stamp_ms
        return last is not None and abs(last - stamp_ms) <= self.TOLERANCE_MS

    async def wait(self, expect_ms: int | None = None) -> bool:
        """Wait for ``notify`` answering the pose stamped ``expect_ms``; False on timeout."""
        loop = asyncio.get_running_loop()
        self._expect_ms = expect_ms
        self._waiter = fut = loop.create_future()
        handle = loop.call_later(self.timeout_s, _expire, fut)
        t0 = time.perf_counter()
        try:
            ok = await fut
        finally:
            handle.cancel()
            self._waiter = None
        return self._count(ok is not False, t0)

    def wait_blocking(self, expect_ms: int | None, readable, read) -> bool:
        """``wait`` without the event loop, for a server that is its loop's only task:
        ``readable(timeout_s)`` blocks until input waits (False: none came), ``read()``
        handles it (its setpoints call ``notify``); False on timeout."""
        self._expect_ms = expect_ms
        self._blocking, self._released = True, False
        t0 = time.perf_counter()
        deadline = t0 + self.timeout_s
        try:
            while not self._released:
                left = deadline - time.perf_counter()
                if left <= 0.0 or not readable(left):
                    break
                read()
        finally:
            self._blocking = False
        return self._count(self._released, t0)

    def _count(self, ok: bool, t0: float) -> bool:
        self.waits += 1
        self.wait_time_s += time.perf_counter() - t0
        if not ok:
            self.timeouts += 1
        return ok


def _expire(fut: asyncio.Future) -> None:
    if not fut.done():
        fut.set_result(False)
