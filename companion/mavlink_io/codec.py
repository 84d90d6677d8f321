"""MAVLink frame codec: the shared framer/parser/packer (``mavwire.codec``) for the companion."""

from __future__ import annotations

from mavwire.codec import MavlinkCodec, load_dialect

__all__ = ["MavlinkCodec", "load_dialect"]
