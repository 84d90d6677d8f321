"""Ground-truth log of the simulated vehicle at a fixed rate (100 Hz), written as .npz or .csv.

Columns (SI, local NED / body FRD, quaternion FRD -> NED, w first):
``t, n, e, d, vn, ve, vd, qw, qx, qy, qz, p, q, r, m1, m2, m3, m4, thrust_sp, armed,
custom_mode, landed``.  The ``.npz`` holds one array per column plus ``counters_*`` scalars;
the ``.csv`` has a header line and the counters as ``# counter name value`` comment lines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mavwire.errors import InputError
from sitl_stub.autopilot import Mode

__all__ = ["GroundTruthLog", "COLUMNS", "LOG_RATE_HZ"]

LOG_RATE_HZ = 100.0
COLUMNS = ("t", "n", "e", "d", "vn", "ve", "vd", "qw", "qx", "qy", "qz", "p", "q", "r",
           "m1", "m2", "m3", "m4", "thrust_sp", "armed", "custom_mode", "landed")


_CHUNK_ROWS = 8192
# a row as MuJoCo holds it, in COLUMNS order: position and velocity north-west-up, q FLU,
# body rates FLU, motors, thrust_sp, armed, custom_mode, landed; NED/FRD at ``array()``
_RAW = 22
_NEG = np.array([2, 3, 5, 6, 9, 10, 12, 13])       # raw columns negated into NED/FRD


class GroundTruthLog:
    """Rows appended by the server; ``save`` writes them (format from the file suffix).

    Rows go into preallocated chunks of raw MuJoCo values (memory flat in flight length, a
    few microseconds a row); the frame conversion (``Dynamics.state``: sign flips only, exact
    in floating point) is done once, over the whole log, by ``array``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.suffix not in (".npz", ".csv"):
            raise InputError(f"{self.path}: log file must end in .npz or .csv")
        parent = self.path.parent
        if not parent.is_dir():
            raise InputError(f"{self.path}: folder {parent} does not exist")
        self._chunks: list = []
        self._chunk = np.empty((_CHUNK_ROWS, _RAW))
        self._n = 0
        self._modes: dict = {}

    def __len__(self) -> int:
        return len(self._chunks) * _CHUNK_ROWS + self._n

    def append(self, sim) -> None:
        """Record the simulation's true state now."""
        if self._n == _CHUNK_ROWS:
            self._chunks.append(self._chunk)
            self._chunk = np.empty((_CHUNK_ROWS, _RAW))
            self._n = 0
        d = sim.dyn.data
        ap = sim.autopilot
        mode = self._modes.get(ap.mode)
        if mode is None:
            mode = self._modes[ap.mode] = float(Mode.custom_mode(ap.mode))
        p0, p1, p2, qw, qx, qy, qz = d.qpos.tolist()
        v0, v1, v2, r0, r1, r2 = d.qvel.tolist()
        self._chunk[self._n] = (sim.time_s, p0, p1, p2, v0, v1, v2, qw, qx, qy, qz, r0, r1, r2,
                                *d.act.tolist(), sim.thrust_sp, ap.armed, mode, ap.landed)
        self._n += 1

    def array(self) -> np.ndarray:
        """All rows, shape (N, len(COLUMNS))."""
        data = np.concatenate(self._chunks + [self._chunk[:self._n]])
        data[:, _NEG] *= -1.0
        return data

    def save(self, counters: dict | None = None) -> Path:
        """Write the log; returns its path."""
        data = self.array()
        counters = counters or {}
        if self.path.suffix == ".npz":
            arrays = {c: data[:, i] for i, c in enumerate(COLUMNS)}
            arrays.update({f"counters_{k}": np.asarray(v) for k, v in counters.items()
                           if isinstance(v, (int, float))})
            np.savez(self.path, **arrays)
        else:
            with open(self.path, "w", encoding="utf-8") as fh:
                for k, v in counters.items():
                    fh.write(f"# counter {k} {v}\n")
                fh.write(",".join(COLUMNS) + "\n")
                np.savetxt(fh, data, delimiter=",", fmt="%.9g")
        return self.path
