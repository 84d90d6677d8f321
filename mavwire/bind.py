"""The address a live (WebSocket) server binds, checked at the edge: the companion's and the
stub's ``--live-host`` / ``--live-port`` are refused the same way, with one clear line."""

from __future__ import annotations

import ipaddress

from mavwire.errors import InputError

__all__ = ["check_bind"]


def check_bind(host: str, port: int) -> tuple[str, int]:
    """``(host, port)`` if ``host`` is an IP address (or ``localhost``) and ``port`` in 0..65535
    (0: any free port); else ``InputError`` naming ``--live-host`` / ``--live-port``."""
    if host != "localhost":
        try:
            ipaddress.ip_address(host)
        except ValueError:
            raise InputError(f"--live-host: expected an IP address to bind (e.g. 127.0.0.1, 0.0.0.0), got {host!r}") from None
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"--live-port: expected a TCP port 0..65535, got {port!r}")
    return host, port
