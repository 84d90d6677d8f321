"""PX4 flight modes in HEARTBEAT.custom_mode: the shared tables (``mavwire.px4_modes``)."""

from __future__ import annotations

from mavwire.px4_modes import PX4_MODES, decode_px4_mode, encode_px4_mode

__all__ = ["encode_px4_mode", "decode_px4_mode", "PX4_MODES"]
