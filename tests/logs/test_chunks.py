"""RowChunks: rows reach the consumer in order; a stalled consumer costs bounded memory."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from companion.errors import InputError
from companion.logs.chunks import RowChunks
from companion.logs.mcap import McapLog


def test_rows_in_order_and_a_stalled_consumer_is_bounded():
    gate = threading.Event()
    seen: list[float] = []

    def consume(rows):
        gate.wait(10.0)
        seen.extend(rows[:, 0].tolist())

    chunks = RowChunks(3, consume, "test-consumer", max_pending_bytes=0)  # at least 4 buffers
    accepted = []
    for k in range(30):
        if chunks.put({"t": float(k)}):
            accepted.append(k)
        else:
            break
    # 4 buffers: the consumer holds one chunk, two wait, the fourth fills and has no buffer to
    # go on with, so it is dropped whole (rows 9-11) and put() says so
    assert accepted == list(range(11))
    gate.set()
    chunks.close()
    assert seen == [float(k) for k in range(9)]
    assert chunks.consumed == 9 and chunks.failure is None


def test_a_failing_consumer_stops_consuming_and_says_why():
    def consume(_rows):
        raise OSError(28, "No space left on device")

    chunks = RowChunks(2, consume, "test-consumer")
    for k in range(6):
        chunks.put({"t": float(k)})
    chunks.close()
    assert chunks.failure == "No space left on device"
    assert chunks.consumed == 0 and chunks.lost == 6


def test_mcap_log_in_a_missing_folder_is_refused(tmp_path):
    with pytest.raises(InputError, match="cannot create the MCAP log"):
        McapLog(tmp_path / "missing" / "deeper")


def test_values_of_the_wrong_width_are_refused():
    chunks = RowChunks(4, lambda rows: None, "test-consumer")
    with pytest.raises(ValueError, match="field 'position'"):
        chunks.put({"t": 0.0, "position": (1.0, 2.0)})
    assert chunks.row == 0 and not np.any(chunks.chunk)
    chunks.close()
