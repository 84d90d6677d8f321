"""The live Foxglove WebSocket server (``companion run --live``), on the flight log's context.

``LiveServer(context, host, port)`` serves every channel of ``context`` (the ``McapLog``'s: the
same channels as ``flight.mcap``) with the ``foxglove.websocket.v1`` protocol of the
``foxglove-sdk`` package. Messages reach it from the log's consumer thread, never from the
control tick; the SDK sends from its own threads and keeps at most ``BACKLOG`` messages per
client (the oldest data dropped first), so a slow viewer cannot hold the flight up.
"""

from __future__ import annotations

from typing import Callable

import foxglove

from companion.errors import InputError
from mavwire.bind import check_bind

__all__ = ["LiveServer", "check_bind", "DEFAULT_PORT", "DEFAULT_HOST", "BACKLOG"]

DEFAULT_PORT = 8765  # Foxglove's default
DEFAULT_HOST = "127.0.0.1"
BACKLOG = 1024


class _Subscriptions:
    """The server's listener (``foxglove.websocket.ServerListener``): a subscription calls
    ``callback(topic)`` (from an SDK thread)."""

    def __init__(self, callback: Callable[[str], None]) -> None:
        self.callback = callback

    def on_subscribe(self, client, channel) -> None:
        try:
            self.callback(channel.topic)
        except Exception:  # noqa: BLE001 - a viewer must never reach the flight
            pass


class LiveServer:
    """A running WebSocket server on ``context`` (``stop()`` ends it; idempotent).
    ``on_subscribe(topic)`` is called when a viewer subscribes (the log repeats its latched
    channels then: ``McapLog.repeat_latched``); it must not block."""

    def __init__(self, context: foxglove.Context, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = "surveillance-companion", on_subscribe: Callable[[str], None] | None = None) -> None:
        host, port = check_bind(host, port)
        listener = None if on_subscribe is None else _Subscriptions(on_subscribe)
        try:
            self._server = foxglove.start_server(name=name, host=host, port=port, context=context,
                                                 message_backlog_size=BACKLOG, server_listener=listener)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types (port taken, ...)
            raise InputError(f"--live-port {port}: cannot serve on {host} ({exc})") from None
        self.host = host

    @property
    def port(self) -> int:
        return self._server.port

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        if self._server is not None:
            self._server.stop()
            self._server = None
