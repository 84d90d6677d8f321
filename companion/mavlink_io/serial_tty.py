"""Opening a POSIX serial device in raw mode, non-blocking (no pyserial; not on Windows)."""

from __future__ import annotations

import os

from mavwire.urls import MavlinkUrl

__all__ = ["open_serial_fd"]


def open_serial_fd(url: MavlinkUrl) -> int:
    """A non-blocking fd of ``url.device`` in raw mode at ``url.baud``; ``OSError`` if not."""
    import termios
    import tty

    fd = os.open(url.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        tty.setraw(fd)
        attrs = termios.tcgetattr(fd)
        speed = getattr(termios, f"B{url.baud}", None)
        if speed is None:
            raise OSError(0, f"baud rate {url.baud} not supported by this system")
        attrs[4] = attrs[5] = speed
        attrs[2] |= termios.CLOCAL | termios.CREAD
        termios.tcsetattr(fd, termios.TCSANOW, attrs)
    except (OSError, termios.error) as exc:
        os.close(fd)
        raise OSError(0, f"cannot configure serial device: {exc}") from exc
    return fd
