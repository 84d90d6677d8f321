"""Where the late setpoints fall (``companion bench latency``): each gap of two pose periods or
more in the survey, put beside what happened in its wall-time window: a garbage collection
(``testkit.bench.profiled --gclog``), a waypoint appended to the path (``gamma_max`` steps), a
tick whose own compute took longer than a period, or none of these."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["read_gclog", "gc_summary", "late_causes", "CAUSES"]

CAUSES = ("gc2", "gc1", "waypoint", "long tick", "other")


def read_gclog(path: Path) -> list[dict]:
    """The collections a ``--gclog`` file holds (none if the file is missing)."""
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def gc_summary(gcs: list[dict], a: float, b: float) -> dict:
    """Per generation, the collections started in monotonic ``[a, b]``: count, total and
    largest CPU ms, largest wall ms."""
    out = {}
    for gen in (0, 1, 2):
        sel = [g for g in gcs if g["gen"] == gen and a <= g["t"] <= b]
        out[gen] = {"n": len(sel), "cpu_ms": sum(g["cpu_ms"] for g in sel),
                    "max_cpu_ms": max((g["cpu_ms"] for g in sel), default=0.0),
                    "max_wall_ms": max((g["wall_ms"] for g in sel), default=0.0)}
    return out


def late_causes(t: np.ndarray, sent: np.ndarray, gamma_max: np.ndarray, tick_us: np.ndarray,
                period_s: float, gcs: list[dict], late: float = 2.0) -> dict[str, int]:
    """Count the setpoint gaps of ``late`` pose periods or more (vehicle time ``t``) by their
    first matching cause, in ``CAUSES`` order, looking in the wall window from the setpoint
    before the gap (``sent``) to the one after it: a generation-2 or -1 collection that
    overlaps it, ``gamma_max`` changed at either end, the closing tick's compute over a period."""
    out = dict.fromkeys(CAUSES, 0)
    if t.size < 2:
        return out
    starts = np.array([g["t"] for g in gcs]) if gcs else np.zeros(0)
    ends = starts + (np.array([g["wall_ms"] for g in gcs]) * 1e-3 if gcs else 0.0)
    gens = np.array([g["gen"] for g in gcs]) if gcs else np.zeros(0, int)
    for i in np.flatnonzero(np.diff(t) >= late * period_s * (1.0 - 1e-6)):
        w0, w1 = sent[i], sent[i + 1]
        overlap = (starts <= w1) & (ends >= w0)
        lo, hi = max(i - 1, 0), min(i + 2, t.size - 1)
        if (overlap & (gens == 2)).any():
            out["gc2"] += 1
        elif (overlap & (gens == 1)).any():
            out["gc1"] += 1
        elif gamma_max[hi] != gamma_max[lo]:
            out["waypoint"] += 1
        elif tick_us[i + 1] > period_s * 1e6:
            out["long tick"] += 1
        else:
            out["other"] += 1
    return out
