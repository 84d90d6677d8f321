"""Tick rows in preallocated chunks, handed whole to a consumer thread (disk, MCAP).

The control thread writes one row per tick into the current chunk (a few microseconds, no
allocation); a full chunk goes to the consumer thread and a spare zeroed buffer takes its
place, so memory is flat in flight length. When the consumer falls behind, new buffers are
made up to ``max_pending_bytes``; past that, rows are dropped and the failure is reported.
"""

from __future__ import annotations

import queue
import threading
from typing import Callable

import numpy as np

from companion.logs.columns import ROW_WIDTH, TICK_COLUMNS, column_slices

__all__ = ["RowChunks", "MAX_PENDING_BYTES"]

MAX_PENDING_BYTES = 32 * 1024 * 1024
SPARE_CHUNKS = 2  # zeroed buffers made at the start, beside the one in use


class RowChunks:
    """Rows of ``TICK_COLUMNS``; ``consume(rows)`` runs in a thread for each full chunk.

    ``consume`` gets a read-only (n, ROW_WIDTH) view valid only during the call; an exception
    it raises stops consuming (``failure`` says why; later rows count in ``lost``).
    """

    def __init__(self, chunk_ticks: int, consume: Callable[[np.ndarray], None], name: str,
                 max_pending_bytes: int = MAX_PENDING_BYTES):
        if chunk_ticks < 1:
            raise ValueError(f"chunk_ticks must be >= 1, got {chunk_ticks}")
        self.chunk_ticks = chunk_ticks
        self._consume = consume
        self._max_buffers = max(4, max_pending_bytes // (chunk_ticks * ROW_WIDTH * 8))
        self._free: queue.SimpleQueue = queue.SimpleQueue()
        for _ in range(SPARE_CHUNKS):
            self._free.put(np.full((chunk_ticks, ROW_WIDTH), 0.0))  # pages touched now, not in flight
        self._buffers = 1 + SPARE_CHUNKS
        self.chunk = np.full((chunk_ticks, ROW_WIDTH), 0.0)
        self.slices = column_slices()
        self.row = 0
        self.handed = 0  # rows handed to the consumer
        self.consumed = 0  # rows the consumer took without failing
        self.lost = 0  # rows handed over but not consumed (after a failure)
        self.failure: str | None = None  # set by the consumer thread
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def __len__(self) -> int:
        return self.handed + self.row

    def put(self, values: dict) -> bool:
        """Write one row; False when it completed a chunk that had to be dropped (consumer too far behind)."""
        row = self.chunk[self.row]
        slices = self.slices
        try:
            for k, v in values.items():
                row[slices[k]] = v
        except KeyError as exc:
            row[:] = 0.0
            raise ValueError(f"tick: unknown field {exc.args[0]!r} (known: {', '.join(TICK_COLUMNS)})") from None
        except (TypeError, ValueError) as exc:
            row[:] = 0.0
            raise ValueError(f"tick: field {k!r} = {v!r} does not fit column of width {TICK_COLUMNS[k]} ({exc})") from None
        self.row += 1
        if self.row == self.chunk_ticks:
            return self.hand_over()
        return True

    def put_row(self, row) -> bool:
        """Write one whole row (``ROW_WIDTH`` numbers in ``TICK_COLUMNS`` order) in one step;
        False as ``put``. A row of another length is a ``ValueError``."""
        try:
            self.chunk[self.row] = row
        except (TypeError, ValueError) as exc:
            raise ValueError(f"tick row: expected {ROW_WIDTH} numbers in TICK_COLUMNS order ({exc})") from None
        self.row += 1
        if self.row == self.chunk_ticks:
            return self.hand_over()
        return True

    def hand_over(self) -> bool:
        """Give the rows written so far to the consumer; False when they were dropped (too far behind)."""
        if not self.row:
            return True
        try:
            spare = self._free.get_nowait()
        except queue.Empty:
            if self._buffers >= self._max_buffers:
                self.row = 0
                self.chunk.fill(0.0)
                return False
            spare = np.full(self.chunk.shape, 0.0)
            self._buffers += 1
        self._queue.put((self.chunk, self.row))
        self.handed += self.row
        self.chunk = spare
        self.row = 0
        return True

    def submit(self, fn: Callable[[], None]) -> None:
        """Run ``fn()`` in the consumer thread after the rows handed over so far."""
        self._queue.put((fn, -1))

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            try:
                if item is None:
                    return
                buf, rows = item
                if rows < 0:
                    if self.failure is None:
                        self._call(buf)
                    continue
                if self.failure is None:
                    view = buf[:rows]
                    view.flags.writeable = False
                    self._call(lambda: self._consume(view))
                    view = None
                    if self.failure is None:
                        self.consumed += rows
                    else:
                        self.lost += rows
                else:
                    self.lost += rows
                buf.fill(0.0)
                self._free.put(buf)
            finally:
                self._queue.task_done()

    def _call(self, fn) -> None:
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - any consumer failure stops the log, never the flight
            self.failure = f"{getattr(exc, 'strerror', None) or exc}"

    def join(self) -> None:
        """Wait until everything handed over has been consumed."""
        self._queue.join()

    def close(self) -> None:
        """Hand over the last rows, consume them, end the thread (idempotent)."""
        if self._thread.is_alive():
            self.hand_over()
            self._queue.put(None)
            self._thread.join()
