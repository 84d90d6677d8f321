"""MAVLink connection URLs: the shared parser (``mavwire.urls``), re-exported for the companion."""

from __future__ import annotations

from mavwire.urls import DEFAULT_SERIAL_BAUD, STANDARD_BAUDS, MavlinkUrl, parse_url

__all__ = ["MavlinkUrl", "parse_url", "DEFAULT_SERIAL_BAUD", "STANDARD_BAUDS"]
