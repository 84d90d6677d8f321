"""COMMAND_LONG with COMMAND_ACK: send, wait, retry, typed failure.

``CommandSender.run(command, params, name)`` sends a COMMAND_LONG to the autopilot and waits
``timeout_s`` (wall clock) for the COMMAND_ACK of that command. With no ack it resends with
``confirmation`` incremented, up to ``retries`` more times, then raises ``CommandError`` with
``result=None``. A ``MAV_RESULT_IN_PROGRESS`` ack stops the resending and the wait goes on for
the final ack for up to ``in_progress_timeout_s``. ``MAV_RESULT_ACCEPTED`` returns; any other
result raises ``CommandError`` carrying it and the last STATUSTEXT received while the
command ran. One command of a given id runs at a time (a second waits for the first).
"""

from __future__ import annotations

import asyncio
import math
import time
from typing import Any, Callable

from companion.mavlink_io.errors import CommandError, LinkError

__all__ = ["CommandSender", "MAV_RESULT_ACCEPTED", "MAV_RESULT_IN_PROGRESS"]

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5


class CommandSender:
    """Commands to one autopilot over one link (see module docstring)."""

    def __init__(self, dialect: Any, send: Callable[[Any], bool],
                 target: Callable[[], tuple[int, int]],
                 statustext: Callable[[], tuple[float, str] | None],
                 timeout_s: float, retries: int, in_progress_timeout_s: float) -> None:
        self._dialect = dialect
        self._send = send
        self._target = target
        self._statustext = statustext
        self.timeout_s = timeout_s
        self.retries = retries
        self.in_progress_timeout_s = in_progress_timeout_s
        self._waiting: dict[int, asyncio.Queue] = {}
        self._locks: dict[int, asyncio.Lock] = {}
        self.sent = 0
        self.retransmitted = 0
        self.unexpected_acks = 0
        self._closed = False

    def on_ack(self, msg: Any) -> None:
        """Feed a COMMAND_ACK from the autopilot."""
        queue = self._waiting.get(msg.command)
        if queue is None:
            self.unexpected_acks += 1
            return
        queue.put_nowait(msg)

    def close(self) -> None:
        """Fail every waiting command with a LinkError."""
        self._closed = True
        for queue in self._waiting.values():
            queue.put_nowait(None)

    async def run(self, command: int, params: tuple[float, ...], name: str,
                  timeout_s: float | None = None, retries: int | None = None) -> Any:
        """Send ``command`` with up to 7 ``params`` (NaN = default); return the accepted ack."""
        if len(params) > 7:
            raise ValueError("COMMAND_LONG takes at most 7 parameters")
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        lock = self._locks.setdefault(command, asyncio.Lock())
        async with lock:
            return await self._run_locked(command, p, name,
                                          self.timeout_s if timeout_s is None else timeout_s,
                                          self.retries if retries is None else retries)

    async def _run_locked(self, command: int, p: list[float], name: str, timeout_s: float,
                          retries: int) -> Any:
        if self._closed:
            raise LinkError(f"{name}: link closed")
        started = time.monotonic()
        queue: asyncio.Queue = asyncio.Queue()
        self._waiting[command] = queue
        try:
            confirmation = 0
            in_progress = False
            deadline = 0.0
            while True:
                if not in_progress:
                    system, component = self._target()
                    msg = self._dialect.MAVLink_command_long_message(
                        system, component, command, confirmation, *p)
                    self._send(msg)
                    self.sent += 1
                    if confirmation:
                        self.retransmitted += 1
                    deadline = time.monotonic() + timeout_s
                ack = await self._next_ack(queue, deadline)
                if ack is None and self._closed:
                    raise LinkError(f"{name}: link closed while waiting for COMMAND_ACK")
                if ack is None:  # timeout
                    if in_progress or confirmation >= retries:
                        raise CommandError(command, name, None, self._text_since(started),
                                           detail=f"{confirmation + 1} attempt(s)")
                    confirmation += 1
                    continue
                if ack.result == MAV_RESULT_IN_PROGRESS:
                    if not in_progress:
                        in_progress = True
                        deadline = time.monotonic() + self.in_progress_timeout_s
                    continue
                if ack.result == MAV_RESULT_ACCEPTED:
                    return ack
                raise CommandError(command, name, int(ack.result), self._text_since(started))
        finally:
            if self._waiting.get(command) is queue:
                del self._waiting[command]

    @staticmethod
    async def _next_ack(queue: asyncio.Queue, deadline: float) -> Any:
        remaining = deadline - time.monotonic()
        if remaining <= 0 and queue.empty():
            return None
        try:
            return await asyncio.wait_for(queue.get(), timeout=max(remaining, 0.0))
        except asyncio.TimeoutError:
            return None

    def _text_since(self, started: float) -> str | None:
        last = self._statustext()
        if last is None or not math.isfinite(last[0]) or last[0] < started:
            return None
        return last[1]
