"""The stub's own telemetry log (``.tlog``) stamped in simulated time.

The format of MAVProxy / QGroundControl / ``pymavlink.mavutil``: each frame preceded by its
time as an 8-byte big-endian count of microseconds since the Unix epoch.  Stamps are the
simulation's clock (``epoch_us`` + sim time), so a replay by the stamps sees the simulated
timeline at any ``--speed``; they never go back (a frame stamped earlier than the previous one
gets the previous stamp).  Frames the stub sends and frames it accepted are both recorded.
"""

from __future__ import annotations

import struct
from pathlib import Path

from mavwire.errors import InputError

__all__ = ["TlogWriter"]

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends stamped frames to ``path`` (buffered; ``close`` flushes)."""

    def __init__(self, path: str | Path, epoch_us: int):
        try:
            self._f = open(path, "wb")
        except OSError as exc:
            raise InputError(f"{path}: cannot write the tlog ({exc.strerror or exc})") from exc
        self.epoch_us = epoch_us
        self.last_us = 0
        self.frames = 0

    def write(self, frame: bytes, sim_time_s: float) -> None:
        us = self.epoch_us + int(sim_time_s * 1e6 + 0.5)
        if us < self.last_us:
            us = self.last_us
        self.last_us = us
        self._f.write(_STAMP.pack(us) + frame)
        self.frames += 1

    def close(self) -> None:
        self._f.close()
