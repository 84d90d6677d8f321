"""``FleetCoverage``: the fleet's footprint segments, each merged into the local residual once.

Every member numbers the segments its own sensor swept (0, 1, 2, ...); a message carries a
contiguous range of them. The receiver keeps, per sender, which numbers it holds, so a
duplicate, a reordered or a late message, or a resend, changes nothing twice; it acks the
count it holds contiguously from 0, and the sender resends from the lowest ack of the live
members (a lost message, a member joining late, a partition that healed).

Map versions (our choice): the segments are places in the fleet's shared local NED frame, not
map values, so a segment flown under the current map version is merged as is. A segment
flown under an *older* version is dropped (counted in ``dropped_stale``, and marked held so it
is not asked for again): the receiver carried its coverage into the new map itself, and the
old map's coverage may not apply where the map changed. A segment of a *newer* version than
ours is neither merged nor acked: it comes again (the sender resends from our ack) once we
have that map. Segments are checked at the edge: finite, inside ``bounds`` grown by
``margin_m``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from companion.fleet.messages import FleetMessage

__all__ = ["FleetCoverage"]


class _Held:
    """The segment numbers held from one sender: a contiguous prefix and the ones beyond it."""

    def __init__(self) -> None:
        self.prefix = 0
        self.beyond: set[int] = set()

    def has(self, k: int) -> bool:
        return k < self.prefix or k in self.beyond

    def add(self, k: int) -> None:
        if k < self.prefix:
            return
        self.beyond.add(k)
        while self.prefix in self.beyond:
            self.beyond.discard(self.prefix)
            self.prefix += 1


class FleetCoverage:
    """The own segments to publish and the others' segments merged into ``sink(p, q)`` once.

    ``own_id``: this vehicle's id; ``map_version``: the local map version (``set_map_version``);
    ``min_length_m``: own observations closer than this to the last are not a new segment.
    """

    def __init__(self, own_id: int, sink: Callable[[np.ndarray, np.ndarray], None], *, bounds=None,
                 margin_m: float = 50.0, map_version: int = 0, min_length_m: float = 0.5) -> None:
        self.own_id = int(own_id)
        self.sink = sink
        self.map_version = int(map_version)
        self.min_length_m = float(min_length_m)
        self.box = None
        if bounds is not None:
            b = [float(x) for x in bounds]
            self.box = (b[0] - margin_m, b[1] + margin_m, b[2] - margin_m, b[3] + margin_m)
        self.own: list[tuple[np.ndarray, np.ndarray, int]] = []  # (p, q, map version)
        self._last_own: np.ndarray | None = None
        self._held: dict[int, _Held] = {}
        self.merged = 0
        self.duplicates = 0
        self.dropped_stale = 0
        self.deferred_newer = 0
        self.refused = 0

    # -- own segments ------------------------------------------------------------------------
    def observe_own(self, xy) -> None:
        """The own sensor was at ``xy`` (north, east): a new own segment once it moved
        ``min_length_m`` (NaN ignored)."""
        p = np.asarray(xy, dtype=float).reshape(2)
        if not np.all(np.isfinite(p)):
            return
        if self._last_own is None:
            self._last_own = p
            self.own.append((p, p.copy(), self.map_version))
        elif math.hypot(*(p - self._last_own)) >= self.min_length_m:
            self.own.append((self._last_own, p, self.map_version))
            self._last_own = p

    def own_range(self, start: int, limit: int) -> tuple[int, np.ndarray, int]:
        """Own segments ``start ..`` (at most ``limit``, all of one map version) for a message:
        ``(first, segments (n, 2, 2), map_version)``."""
        start = max(0, min(int(start), len(self.own)))
        if start >= len(self.own):
            return start, np.zeros((0, 2, 2)), self.map_version
        version = self.own[start][2]
        out = []
        for p, q, v in self.own[start : start + int(limit)]:
            if v != version:
                break
            out.append((p, q))
        return start, np.asarray(out, dtype=float).reshape(-1, 2, 2), version

    # -- the others' -------------------------------------------------------------------------
    def set_map_version(self, version: int) -> None:
        self.map_version = int(version)

    def held(self, vehicle_id: int) -> int:
        """How many of ``vehicle_id``'s segments are held contiguously from 0 (the ack)."""
        h = self._held.get(int(vehicle_id))
        return 0 if h is None else h.prefix

    def acks(self) -> tuple[tuple[int, int], ...]:
        return tuple(sorted((v, h.prefix) for v, h in self._held.items()))

    def _inside(self, seg: np.ndarray) -> bool:
        if not np.all(np.isfinite(seg)):
            return False
        if self.box is None:
            return True
        n, e = seg[:, 0], seg[:, 1]
        b = self.box
        return bool(np.all((n >= b[0]) & (n <= b[1]) & (e >= b[2]) & (e <= b[3])))

    def receive(self, m: FleetMessage) -> int:
        """Merge ``m``'s segments not held yet (module docstring); returns how many merged."""
        if m.vehicle_id == self.own_id or len(m.segments) == 0:
            return 0
        if m.map_version > self.map_version:
            self.deferred_newer += len(m.segments)
            return 0
        h = self._held.setdefault(m.vehicle_id, _Held())
        stale = m.map_version < self.map_version
        n = 0
        for k, seg in enumerate(np.asarray(m.segments, dtype=float).reshape(-1, 2, 2)):
            idx = m.first_segment + k
            if h.has(idx):
                self.duplicates += 1
                continue
            h.add(idx)
            if stale:
                self.dropped_stale += 1
            elif not self._inside(seg):
                self.refused += 1
            else:
                self.sink(seg[0], seg[1])
                n += 1
        self.merged += n
        return n
