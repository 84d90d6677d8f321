"""The MCAP log's per-tick JSON messages from one ``%`` format: the same text as ``json.dumps``
of the message built from named fields (the reference), on random rows."""

from __future__ import annotations

import json

import numpy as np
import pytest

from companion.logs.columns import ROW_WIDTH, TICK_COLUMNS
from companion.logs.mcap import JSON_FIELDS, _json_of, json_encoder


def _values(row: list) -> dict:
    out, a = {}, 0
    for name, w in TICK_COLUMNS.items():
        out[name] = row[a] if w == 1 else row[a:a + w]
        a += w
    return out


@pytest.mark.parametrize("kind", sorted(JSON_FIELDS))
def test_encoder_text_equals_json_dumps(kind):
    rng = np.random.default_rng(11)
    enc = json_encoder(kind)
    for scale in (1e-300, 1e-3, 1.0, 1e6, 1e300):
        rows = (rng.normal(size=(50, ROW_WIDTH)) * scale).tolist()
        rows.append([0.0] * ROW_WIDTH)
        rows.append([-0.0] * ROW_WIDTH)
        for row in rows:
            values = _values(row)
            ref = values if kind == "tick" else _json_of(kind, values)
            assert enc(row) == json.dumps(ref)
            assert json.loads(enc(row)) == ref
