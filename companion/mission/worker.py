"""The survey's worker thread: the planner and the map source, off the control path.

A thread, not a process: the planner's work is numpy (which releases the GIL in its inner
loops) and a process would have to pickle every map (a 5000² grid is 200 MB) and the
planner's state both ways at each update; a thread shares them. The thread owns the waypoint
source and the map source: every call into them happens here, in order, so neither needs to
be thread-safe. The event loop talks to it through two thread-safe queues: commands in
(``observe``), results out (waypoints into a bounded buffer, map news as events).
"""

from __future__ import annotations

import collections
import queue
import threading
import time
from typing import Any

__all__ = ["SurveyWorker"]


class SurveyWorker:
    """Keeps ``depth`` waypoints of ``source`` computed ahead; polls ``map_source`` every
    ``poll_period_s`` wall seconds (a new map goes to the planner here, and is reported by
    ``events()``); ``observe(xy, t)`` feeds the planner and the ``estimator``."""

    def __init__(self, source, *, depth: int, map_source=None, estimator=None,
                 poll_period_s: float = 0.5, first=None) -> None:
        self.source = source
        self.map_source = map_source
        self.estimator = estimator
        self.depth = int(depth)
        self.poll_period_s = float(poll_period_s)
        self._buffer: collections.deque = collections.deque()
        # The last waypoints handed to the follower: the committed path a replan continues
        # (issue 12: a new plan starts from it, in its direction, never reversing abruptly).
        self._handed: collections.deque = collections.deque(maxlen=3)
        if first is not None:
            self._buffer.append(first)
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._events: collections.deque = collections.deque()
        self._exhausted = False
        self._stop = threading.Event()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="survey-worker", daemon=True)

    # -- event-loop side ----------------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def take(self):
        """The next computed waypoint, or None if none is ready (never waits)."""
        try:
            wp = self._buffer.popleft()
        except IndexError:
            return None
        self._handed.append((float(wp.xy[0]), float(wp.xy[1])))
        self._inbox.put(("wake",))
        return wp

    def exhausted(self) -> bool:
        """True once the source has no more waypoints and the buffer is empty."""
        return (self._exhausted or self.error is not None) and not self._buffer

    def observe(self, xy, t: float) -> None:
        self._inbox.put(("observe", xy, t))

    def observe_pose(self, position_ned, q_wxyz, speed: float, t: float) -> None:
        """Issue 15: the pose flown, for the footprint of the sensor from it."""
        self._inbox.put(("pose", position_ned, q_wxyz, speed, t))

    def events(self) -> list[tuple[str, Any]]:
        """What happened since the last call: ("map", new_map) | ("map_error", text)."""
        out = []
        while self._events:
            out.append(self._events.popleft())
        return out

    def close(self, timeout_s: float = 1.0) -> None:
        self._stop.set()
        self._inbox.put(("stop",))
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    # -- worker side ----------------------------------------------------------------------------
    def _run(self) -> None:
        next_poll = time.monotonic() + self.poll_period_s
        last_error = None
        while not self._stop.is_set():
            try:
                self._handle_pending()  # observations first: the next waypoint uses them
                if len(self._buffer) < self.depth and not self._exhausted and self.error is None:
                    if self.source.done:
                        self._exhausted = True
                    else:
                        self._buffer.append(self.source.next_waypoint())
                    continue
                if self.map_source is not None and time.monotonic() >= next_poll:
                    last_error = self._poll(last_error)
                    next_poll = time.monotonic() + self.poll_period_s
                    continue
                wait = next_poll - time.monotonic() if self.map_source is not None else 0.5
                try:
                    item = self._inbox.get(timeout=min(max(wait, 0.0), 0.5))
                except queue.Empty:
                    continue
                self._handle(item)
            except StopIteration:
                self._exhausted = True
            except Exception as exc:  # noqa: BLE001 - reported to the mission, not raised here
                self.error = exc
                return

    def _handle_pending(self) -> None:
        while True:
            try:
                item = self._inbox.get_nowait()
            except queue.Empty:
                return
            self._handle(item)

    def _handle(self, item) -> None:
        if item[0] == "observe":
            _, xy, t = item
            self.source.observe(xy)
            if self.estimator is not None:
                self.estimator.observe(xy, t)
        elif item[0] == "pose":
            _, pos, q, speed, t = item
            self.source.observe_pose(pos, q, speed)
            if self.estimator is not None:
                self.estimator.observe_pose(pos, q, speed, t)

    def _poll(self, last_error):
        try:
            new = self.map_source.poll()
        except Exception as exc:  # noqa: BLE001 - a source must not stop the flight
            self._events.append(("map_error", f"map source failed: {exc}"))
            return last_error
        if new is None:
            err = self.map_source.last_error
            if err and err != last_error:
                self._events.append(("map_error", f"map update refused, keeping the previous map: {err}"))
            return err or last_error
        self._buffer.clear()  # computed on the old map, not handed out yet
        self.source.update_map(new, committed=list(self._handed) or None)
        self._exhausted = False
        self._events.append(("map", new))
        return last_error
