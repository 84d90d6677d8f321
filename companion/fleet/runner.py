"""``FleetRunner``: a fleet member's own thread in a flight (issue 18).

Steps the ``FleetNode`` on the wall clock (``time.monotonic``: link health and the fleet's
rhythm are wall time, like the MAVLink watchdog) ``step_hz`` times a second, keeps the measured
separation to the nearest airborne member (its smallest horizontal and vertical distances while
it was airborne itself, from the positions on the wire: its own real one in a flight), and at the end writes ``fleet.json`` into the flight log folder: the events
(members joined and lost), the peers, the bytes published, the segments merged and refused.
"""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

from companion.fleet.messages import FLAG_GROUNDED

__all__ = ["FleetRunner"]


class FleetRunner:
    """Runs ``node.step`` in a thread (module docstring); ``close()`` stops it and the bus."""

    def __init__(self, node, *, step_hz: float = 20.0) -> None:
        self.node = node
        self.period = 1.0 / float(step_hz)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fleet", daemon=True)
        self.t0 = time.monotonic()
        self.min_horizontal_m = math.inf
        self.min_separation_record: tuple[float, float, int] | None = None
        self.error: str | None = None

    def start(self) -> None:
        self.t0 = time.monotonic()
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.node.step(time.monotonic())
                near = self._nearest()
                if near is not None and near[0] < self.min_horizontal_m:
                    self.min_horizontal_m = near[0]
                    self.min_separation_record = near
            except Exception as exc:  # noqa: BLE001 - the fleet must not stop the flight
                self.error = repr(exc)
            self._stop.wait(self.period)

    def _nearest(self):
        """The nearest airborne member to this one while it is airborne itself (its own position
        from ``FleetNode.locate`` in a flight; else the survey's position at its layer), or None."""
        loc = self.node.located
        if loc is not None:
            return None if loc[1] & FLAG_GROUNDED else self.node.nearest(loc[0])
        xy = self.node.position_xy
        return None if xy is None else self.node.nearest((float(xy[0]), float(xy[1]), -self.node.altitude_m))

    def summary(self) -> dict:
        n = self.node
        cov = n.coverage
        wall = max(time.monotonic() - self.t0, 1e-9)
        rec = self.min_separation_record
        return {
            "vehicle_id": n.vehicle_id,
            "altitude_m": n.altitude_m,
            "events": [{"wall_s": t - self.t0, "kind": k, "vehicle_id": v} for t, k, v in n.events],
            "peers": sorted(n.peers),
            "messages_received": n.received,
            "messages_refused": n.refused,
            "bytes_sent": n.bus.sent_bytes,
            "bytes_per_s": n.bus.sent_bytes / wall,
            "own_segments": len(cov.own),
            "segments_merged": cov.merged,
            "segments_duplicate": cov.duplicates,
            "segments_stale": cov.dropped_stale,
            "tasks": n.tasks.tolist(),
            "min_horizontal_separation_m": None if rec is None else rec[0],
            "vertical_at_min_m": None if rec is None else rec[1],
            "nearest_member": None if rec is None else rec[2],
            "error": self.error,
        }

    def close(self, log_dir: str | Path | None = None) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(1.0)
        if log_dir is not None:
            Path(log_dir, "fleet.json").write_text(json.dumps(self.summary(), indent=1))
        self.node.bus.close()
