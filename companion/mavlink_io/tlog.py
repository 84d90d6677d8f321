"""``.tlog`` writer: every raw MAVLink frame with its wall-clock receive/send time.

The standard telemetry log format (QGroundControl, MAVProxy, pymavlink's ``mavlogdump.py``):
for each frame, an 8-byte big-endian unsigned integer of microseconds since the Unix epoch,
followed by the raw frame bytes. ``TlogWriter.observe`` has the signature of the transport's
frame observer, so ``transport.add_frame_observer(writer.observe)`` records both directions.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import BinaryIO

__all__ = ["TlogWriter"]

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append MAVLink frames to a ``.tlog`` file (buffered; ``close()`` flushes).

    ``directions`` selects which frames are written: any of ``"rx"`` and ``"tx"``.
    """

    def __init__(self, path: str | Path, directions: tuple[str, ...] = ("rx", "tx"),
                 buffer_bytes: int = 1 << 16) -> None:
        self.path = Path(path)
        self._file: BinaryIO | None = open(self.path, "wb", buffering=buffer_bytes)
        self._directions = frozenset(directions)
        self.frames_written = 0

    def observe(self, direction: str, wall_time_s: float, frame: bytes) -> None:
        """Frame observer: write ``frame`` stamped with ``wall_time_s`` (Unix seconds)."""
        if self._file is None or direction not in self._directions:
            return
        self._file.write(_STAMP.pack(max(0, int(wall_time_s * 1e6))))
        self._file.write(frame)
        self.frames_written += 1

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Flush and close; further frames are ignored."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
