"""The stub's ``--url``: where it listens and where it sends, PX4 SITL defaults otherwise.

Accepted forms (MAVSDK and pymavlink spellings), seen from the stub:

- ``udp://:PORT``, ``udp://HOST:PORT``, ``udpin://HOST:PORT``, ``udp:HOST:PORT``,
  ``udpin:HOST:PORT``: listen on HOST:PORT (empty host = all interfaces); send to
  ``127.0.0.1:14540+I`` until a client talks, then to the client (PX4 behaviour);
- ``udpout://HOST:PORT``, ``udpout:HOST:PORT``: send to HOST:PORT, listen on ``14580+I``.
- none: listen on ``14580+I``, send to ``127.0.0.1:14540+I`` (PX4 SITL instance I).
"""

from __future__ import annotations

import socket

from companion.errors import InputError

__all__ = ["UrlError", "resolve_endpoint"]


class UrlError(InputError):
    """A --url the stub cannot use."""


def _host_port(rest: str, url: str) -> tuple[str, int]:
    host, sep, port_s = rest.rpartition(":")
    if not sep:
        raise UrlError(f"{url}: expected HOST:PORT after the scheme")
    try:
        port = int(port_s)
    except ValueError:
        raise UrlError(f"{url}: port {port_s!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise UrlError(f"{url}: port {port} outside 0..65535")
    host = host.strip("[]")
    if host:
        try:
            host = socket.gethostbyname(host)
        except OSError:
            raise UrlError(f"{url}: unknown host {host!r}") from None
    return host, port


def resolve_endpoint(url: str | None, instance: int = 0):
    """(bind_host, bind_port, remote_addr) for a URL (or the PX4 defaults for instance I)."""
    default_bind = ("0.0.0.0", 14580 + instance)
    default_remote = ("127.0.0.1", 14540 + instance)
    if url is None:
        return default_bind[0], default_bind[1], default_remote
    if not isinstance(url, str) or not url.strip():
        raise UrlError("empty --url")
    url = url.strip()
    for scheme, listen in (("udpin://", True), ("udpout://", False), ("udp://", True),
                           ("udpin:", True), ("udpout:", False), ("udp:", True)):
        if url.startswith(scheme):
            host, port = _host_port(url[len(scheme):], url)
            if listen:
                return host or "0.0.0.0", port, default_remote
            if port == 0:
                raise UrlError(f"{url}: a destination port cannot be 0")
            return default_bind[0], default_bind[1], (host or "127.0.0.1", port)
    raise UrlError(f"{url}: unsupported URL (use udp://:PORT, udpin://HOST:PORT, "
                   f"udpout://HOST:PORT)")
