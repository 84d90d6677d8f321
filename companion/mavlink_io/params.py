"""The MAVLink parameter protocol, client side: PARAM_REQUEST_READ / PARAM_SET -> PARAM_VALUE."""

from __future__ import annotations

import asyncio
import math
from typing import Any, Callable

from companion.mavlink_io.errors import CommandError

__all__ = ["ParamClient"]


def _check_name(name: str) -> None:
    if not isinstance(name, str) or not 0 < len(name) <= 16 or not name.isascii():
        raise ValueError(f"parameter name {name!r}: 1-16 ASCII characters")


class ParamClient:
    """Sends requests with ``send(msg)`` to ``target()``; ``on_value(msg)`` for every
    PARAM_VALUE from the autopilot. Timeouts and retries from the ``LinkConfig``."""

    def __init__(self, dialect, send: Callable[[Any], bool], target: Callable[[], tuple[int, int]],
                 config) -> None:
        self.dialect = dialect
        self._send = send
        self._target = target
        self.config = config
        self._waiting: dict[str, asyncio.Queue] = {}

    def on_value(self, msg: Any) -> None:
        name = msg.param_id
        if isinstance(name, bytes):
            name = name.decode("ascii", errors="replace")
        queue = self._waiting.get(str(name).split("\x00", 1)[0])
        if queue is not None:
            queue.put_nowait(msg)

    async def _exchange(self, name: str, make: Callable[[int, int], Any], what: str,
                        timeout_s: float | None) -> float:
        system, component = self._target()
        timeout = self.config.command_timeout_s if timeout_s is None else timeout_s
        queue: asyncio.Queue = asyncio.Queue()
        self._waiting[name] = queue
        try:
            for _ in range(self.config.command_retries + 1):
                self._send(make(system, component))
                try:
                    answer = await asyncio.wait_for(queue.get(), timeout)
                except asyncio.TimeoutError:
                    continue
                return float(answer.param_value)
        finally:
            del self._waiting[name]
        raise CommandError(0, f"{what} {name}", None, detail="no PARAM_VALUE answer")

    async def read(self, name: str, timeout_s: float | None = None) -> float:
        """The autopilot's value of ``name`` (PARAM_REQUEST_READ by name)."""
        _check_name(name)
        return await self._exchange(
            name, lambda s, c: self.dialect.MAVLink_param_request_read_message(
                s, c, name.encode("ascii"), -1), "PARAM_REQUEST_READ", timeout_s)

    async def set(self, name: str, value: float, timeout_s: float | None = None) -> float:
        """PARAM_SET a REAL32 parameter; the echoed value."""
        _check_name(name)
        if not math.isfinite(value):
            raise ValueError(f"parameter {name!r} = {value!r}: bad name or non-finite value")
        return await self._exchange(
            name, lambda s, c: self.dialect.MAVLink_param_set_message(
                s, c, name.encode("ascii"), float(value), 9), "PARAM_SET", timeout_s)
