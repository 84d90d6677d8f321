"""Reading a flight's MCAP log back (``mcap`` reader): the tick columns of ``/companion/tick``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.logs.columns import TICK_COLUMNS

__all__ = ["read_mcap_ticks", "TICK_TOPIC"]

TICK_TOPIC = "/companion/tick"


def read_mcap_ticks(path: str | Path) -> dict[str, np.ndarray]:
    """One array per column of ``TICK_COLUMNS`` from the tick channel, in log-time order."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    cols: dict[str, list] = {k: [] for k in TICK_COLUMNS}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            for _schema, _channel, message in reader.iter_messages(topics=[TICK_TOPIC], log_time_order=True):
                rec = json.loads(message.data)
                for k in TICK_COLUMNS:
                    cols[k].append(rec.get(k, 0.0 if TICK_COLUMNS[k] == 1 else [0.0] * TICK_COLUMNS[k]))
    except (McapError, OSError, ValueError, EOFError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: unreadable MCAP log ({type(exc).__name__}: {exc})") from None
    if not cols["t"]:
        raise InputError(f"{path}: no {TICK_TOPIC} messages")
    try:
        return {k: np.asarray(v, dtype=np.float64) for k, v in cols.items()}
    except (ValueError, TypeError) as exc:
        raise InputError(f"{path}: malformed {TICK_TOPIC} message ({exc})") from None
