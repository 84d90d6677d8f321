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


class GroundTruthLog:
    """Rows appended by the server; ``save`` writes them (format from the file suffix)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.suffix not in (".npz", ".csv"):
            raise InputError(f"{self.path}: log file must end in .npz or .csv")
        parent = self.path.parent
        if not parent.is_dir():
            raise InputError(f"{self.path}: folder {parent} does not exist")
        self.rows: list = []

    def append(self, sim) -> None:
        """Record the simulation's true state now."""
        pos, vel, q, rates = sim.dyn.state()
        ap = sim.autopilot
        self.rows.append((sim.time_s, *pos, *vel, *q, *rates, *sim.dyn.motor_outputs(),
                          sim.thrust_sp, float(ap.armed), float(Mode.custom_mode(ap.mode)),
                          float(ap.landed)))

    def array(self) -> np.ndarray:
        """All rows, shape (N, len(COLUMNS))."""
        if not self.rows:
            return np.zeros((0, len(COLUMNS)))
        return np.asarray(self.rows, dtype=float)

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
