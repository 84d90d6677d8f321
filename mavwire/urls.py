"""MAVLink connection URLs: MAVSDK's forms and pymavlink's forms, parsed into one value.

Accepted (``HOST`` may be empty in the listening forms, meaning ``0.0.0.0``):

==============================  ===========  ==================================================
URL                             kind         meaning
==============================  ===========  ==================================================
``udp://:14540``                 udpin        listen on UDP 14540 (MAVSDK's historical form)
``udp://0.0.0.0:14540``          udpin        idem, explicit bind address
``udpin://HOST:PORT``            udpin        listen; the peer is learnt from the first datagram
``udpout://HOST:PORT``           udpout       send to HOST:PORT (bound to an ephemeral port)
``tcp://HOST:PORT``              tcpout       connect to a TCP server (MAVSDK ``tcpout://``)
``tcpout://HOST:PORT``           tcpout       idem
``tcpin://HOST:PORT``            tcpin        accept one TCP client at a time
``serial:///dev/ttyUSB0:57600``  serial       serial device and baud rate (MAVSDK form)
``udpin:0.0.0.0:14540``          udpin        pymavlink form
``udpout:127.0.0.1:14580``       udpout       pymavlink form
``udp:HOST:PORT``                udpin        pymavlink form (``udp:`` listens in pymavlink)
``tcp:HOST:PORT``                tcpout       pymavlink form
``tcpin:HOST:PORT``              tcpin        pymavlink form
``/dev/ttyACM0,57600``           serial       pymavlink form (``/dev/ttyACM0`` alone: 57600)
==============================  ===========  ==================================================

``parse_url`` returns a frozen ``MavlinkUrl``; anything else is a ``UrlError`` naming the URL
and the problem. ``MavlinkUrl.mavsdk_url()`` gives the URL in MAVSDK v4's spelling.
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass
from typing import Literal

from mavwire.errors import UrlError

__all__ = ["MavlinkUrl", "parse_url", "DEFAULT_SERIAL_BAUD", "STANDARD_BAUDS"]

Kind = Literal["udpin", "udpout", "tcpin", "tcpout", "serial"]

DEFAULT_SERIAL_BAUD = 57600
STANDARD_BAUDS = (
    1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000,
    921600, 1000000, 1500000, 2000000, 3000000,
)
_HOSTNAME = re.compile(r"^(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
                       r"(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?)*$")
_SCHEMES = {"udp": "udpin", "udpin": "udpin", "udpout": "udpout", "tcp": "tcpout",
            "tcpout": "tcpout", "tcpin": "tcpin"}


@dataclass(frozen=True)
class MavlinkUrl:
    """A parsed MAVLink URL.

    ``host``/``port`` are set for network kinds (for ``udpin``/``tcpin`` the local bind
    address, for ``udpout``/``tcpout`` the remote address); ``device``/``baud`` for serial.
    ``text`` is the URL as given.
    """

    kind: Kind
    text: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    @property
    def listens(self) -> bool:
        """True when this end waits for the peer (udpin, tcpin)."""
        return self.kind in ("udpin", "tcpin")

    def mavsdk_url(self) -> str:
        """The URL in MAVSDK v4's spelling (``udpin://``, ``udpout://``, ``tcpout://``, ...)."""
        if self.kind == "serial":
            return f"serial://{self.device}:{self.baud}"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.kind}://{host}:{self.port}"

    def __str__(self) -> str:
        return self.text


def _fail(text: str, problem: str) -> UrlError:
    return UrlError(f"MAVLink URL {text!r}: {problem}")


def _port(text: str, value: str, allow_zero: bool) -> int:
    if not value:
        raise _fail(text, "missing port number")
    if not value.isdigit():
        raise _fail(text, f"port {value!r} is not a number")
    port = int(value)
    if port > 65535 or (port == 0 and not allow_zero):
        lo = 0 if allow_zero else 1
        raise _fail(text, f"port {port} is outside {lo}..65535")
    return port


def _host(text: str, value: str, listening: bool) -> str:
    if value.startswith("[") and value.endswith("]"):
        value = value[1:-1]
        try:
            ipaddress.IPv6Address(value)
        except ValueError:
            raise _fail(text, f"{value!r} is not an IPv6 address") from None
        return value
    if not value:
        if listening:
            return "0.0.0.0"
        raise _fail(text, "missing host to send to")
    try:
        ipaddress.ip_address(value)
        return value
    except ValueError:
        pass
    if re.fullmatch(r"[0-9.]+", value):
        raise _fail(text, f"{value!r} is not a valid IPv4 address")
    if not _HOSTNAME.match(value):
        raise _fail(text, f"{value!r} is not a valid host name")
    return value


def _host_port(text: str, rest: str, kind: Kind) -> MavlinkUrl:
    if "/" in rest or "?" in rest or "#" in rest:
        raise _fail(text, "unexpected path or query after HOST:PORT")
    if rest.startswith("["):
        end = rest.find("]")
        if end < 0:
            raise _fail(text, "unterminated IPv6 address")
        host_s, sep, port_s = rest[: end + 1], rest[end + 1 : end + 2], rest[end + 2 :]
        if sep != ":":
            raise _fail(text, "expected HOST:PORT")
    else:
        host_s, sep, port_s = rest.rpartition(":")
        if not sep:
            raise _fail(text, "expected HOST:PORT (missing ':PORT')")
        if ":" in host_s:
            raise _fail(text, "too many ':' (IPv6 addresses go in brackets)")
    listening = kind in ("udpin", "tcpin")
    host = _host(text, host_s, listening)
    port = _port(text, port_s, allow_zero=listening)
    if not listening and host in ("0.0.0.0", "::"):
        raise _fail(text, f"cannot send to the wildcard address {host}")
    return MavlinkUrl(kind=kind, text=text, host=host, port=port)


def _serial(text: str, device: str, baud_s: str | None) -> MavlinkUrl:
    if not device:
        raise _fail(text, "missing serial device path")
    if not (device.startswith("/") or re.fullmatch(r"COM[0-9]+", device)):
        raise _fail(text, f"serial device {device!r} is not an absolute path")
    if any(c.isspace() for c in device) or "\x00" in device:
        raise _fail(text, "serial device path contains white space")
    if baud_s is None:
        baud = DEFAULT_SERIAL_BAUD
    else:
        if not baud_s.isdigit():
            raise _fail(text, f"baud rate {baud_s!r} is not a number")
        baud = int(baud_s)
        if baud not in STANDARD_BAUDS:
            raise _fail(text, f"baud rate {baud} is not a standard rate "
                              f"({', '.join(map(str, STANDARD_BAUDS))})")
    return MavlinkUrl(kind="serial", text=text, device=device, baud=baud)


def parse_url(text: str) -> MavlinkUrl:
    """Parse a MAVLink URL (MAVSDK or pymavlink form); raise ``UrlError`` if it is unusable."""
    if not isinstance(text, str):
        raise UrlError(f"MAVLink URL {text!r}: expected a string, got {type(text).__name__}")
    url = text.strip()
    if not url:
        raise _fail(text, "empty URL")
    if any(ord(c) < 32 or ord(c) == 127 for c in url):
        raise _fail(text, "contains control characters")
    if "://" in url:
        scheme, _, rest = url.partition("://")
        scheme = scheme.lower()
        if scheme == "serial":
            dev, sep, baud = rest.rpartition(":")
            if not sep:
                raise _fail(text, "expected serial:///dev/DEVICE:BAUD")
            return _serial(text, dev, baud)
        if scheme not in _SCHEMES:
            raise _fail(text, f"unknown scheme {scheme!r} (expected udp, udpin, udpout, tcp, "
                              "tcpin, tcpout or serial)")
        return _host_port(text, rest, _SCHEMES[scheme])
    if url.startswith("/") or re.match(r"COM[0-9]+", url):
        dev, sep, baud = url.partition(",")
        if sep and not baud:
            raise _fail(text, "missing baud rate after ','")
        return _serial(text, dev, baud if sep else None)
    scheme, sep, rest = url.partition(":")
    if sep and scheme.lower() in _SCHEMES:
        return _host_port(text, rest, _SCHEMES[scheme.lower()])
    raise _fail(text, "not a MAVLink URL (expected e.g. udp://:14540, udpin://0.0.0.0:14540, "
                      "udpout://127.0.0.1:14580, tcp://HOST:PORT, serial:///dev/ttyUSB0:57600)")
