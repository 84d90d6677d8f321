"""Reading a flight's MCAP log back (``mcap`` reader): the tick columns of ``/companion/tick``.

Logs since issue 13 carry the ticks as protobuf ``companion.Ticks`` batches (one per chunk of
rows, ``companion.logs.tick_wire``); older ones as one JSON ``companion.Tick`` per tick. Both read.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.logs.columns import TICK_COLUMNS
from companion.logs.tick_wire import decode_ticks

__all__ = ["read_mcap_ticks", "TICK_TOPIC"]

TICK_TOPIC = "/companion/tick"


def read_mcap_ticks(path: str | Path) -> dict[str, np.ndarray]:
    """One array per column of ``TICK_COLUMNS`` from the tick channel, in log-time order."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    batches: list[dict] = []
    rows: dict[str, list] = {k: [] for k in TICK_COLUMNS}  # the JSON messages of older logs
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            for _schema, channel, message in reader.iter_messages(topics=[TICK_TOPIC], log_time_order=True):
                if channel.message_encoding == "protobuf":
                    batches.append(decode_ticks(message.data))
                    continue
                rec = json.loads(message.data)
                for k in TICK_COLUMNS:
                    rows[k].append(rec.get(k, 0.0 if TICK_COLUMNS[k] == 1 else [0.0] * TICK_COLUMNS[k]))
    except (McapError, OSError, ValueError, EOFError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: unreadable MCAP log ({type(exc).__name__}: {exc})") from None
    if rows["t"]:
        try:
            batches.append({k: np.asarray(v, dtype=np.float64) for k, v in rows.items()})
        except (ValueError, TypeError) as exc:
            raise InputError(f"{path}: malformed {TICK_TOPIC} message ({exc})") from None
    if not batches or not sum(len(b["t"]) for b in batches):
        raise InputError(f"{path}: no {TICK_TOPIC} messages")
    return {k: np.concatenate([b[k] for b in batches]) for k in TICK_COLUMNS}
