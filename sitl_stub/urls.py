"""The stub's ``--url``: where it listens and where it sends, PX4 SITL defaults otherwise.

The URL is parsed by the shared parser (``mavwire.urls.parse_url``: MAVSDK and pymavlink
spellings); the stub speaks UDP only. Seen from the stub:

- ``udp://:PORT``, ``udp://HOST:PORT``, ``udpin://HOST:PORT``, ``udp:HOST:PORT``,
  ``udpin:HOST:PORT``: listen on HOST:PORT (empty host = all interfaces); send to
  ``127.0.0.1:14540+I`` until a client talks, then to the client (PX4 behaviour);
- ``udpout://HOST:PORT``, ``udpout:HOST:PORT``: send to HOST:PORT, listen on ``14580+I``.
- none: listen on ``14580+I``, send to ``127.0.0.1:14540+I`` (PX4 SITL instance I).
"""

from __future__ import annotations

import socket

from mavwire.errors import UrlError
from mavwire.urls import parse_url

__all__ = ["UrlError", "resolve_endpoint"]


def _resolve(host: str, url: str) -> str:
    try:
        return socket.gethostbyname(host)
    except OSError:
        raise UrlError(f"MAVLink URL {url!r}: unknown host {host!r}") from None


def resolve_endpoint(url: str | None, instance: int = 0):
    """(bind_host, bind_port, remote_addr) for a URL (or the PX4 defaults for instance I)."""
    default_bind = ("0.0.0.0", 14580 + instance)
    default_remote = ("127.0.0.1", 14540 + instance)
    if url is None:
        return default_bind[0], default_bind[1], default_remote
    parsed = parse_url(url)
    if parsed.kind == "udpin":
        return _resolve(parsed.host, url), parsed.port, default_remote
    if parsed.kind == "udpout":
        return default_bind[0], default_bind[1], (_resolve(parsed.host, url), parsed.port)
    raise UrlError(f"MAVLink URL {url!r}: unsupported URL for the stub, which speaks UDP only "
                   "(use udp://:PORT, udpin://HOST:PORT or udpout://HOST:PORT)")
