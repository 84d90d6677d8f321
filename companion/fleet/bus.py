"""The fleet's transport contract and an in-memory bus with loss, duplicates and reordering.

``FleetBus`` is all a member needs: ``publish(bytes)`` to every other member, ``receive()``
the messages arrived since the last call (never waits), ``close()``. ``zenoh_bus.ZenohBus``
implements it over Zenoh; ``MemoryHub`` gives in-process endpoints for tests and benches, with
seeded message loss, duplication and reordering and network partitions.
"""

from __future__ import annotations

import collections
import threading
from typing import Protocol

import numpy as np

__all__ = ["FleetBus", "MemoryHub", "MemoryBus"]


class FleetBus(Protocol):
    """A member's link to the others (module docstring); ``sent_bytes``: payload bytes published."""

    sent_bytes: int

    def publish(self, data: bytes) -> None: ...

    def receive(self) -> list[bytes]: ...

    def close(self) -> None: ...


class MemoryBus:
    """One endpoint of a ``MemoryHub``; counts what it sent (``sent_bytes``, ``sent``)."""

    def __init__(self, hub: "MemoryHub", name: str) -> None:
        self.hub = hub
        self.name = name
        self.inbox: collections.deque = collections.deque()
        self.closed = False
        self.sent = 0
        self.sent_bytes = 0

    def publish(self, data: bytes) -> None:
        if self.closed:
            return
        self.sent += 1
        self.sent_bytes += len(data)
        self.hub._deliver(self, bytes(data))

    def receive(self) -> list[bytes]:
        out = []
        while self.inbox:
            out.append(self.inbox.popleft())
        return out

    def close(self) -> None:
        self.closed = True
        self.hub._leave(self)


class MemoryHub:
    """In-process pub/sub: what one endpoint publishes reaches every other open endpoint in its
    partition, each copy lost with probability ``loss``, doubled with ``duplicate`` and held
    back behind the next message with ``reorder`` (seeded ``seed``)."""

    def __init__(self, *, loss: float = 0.0, duplicate: float = 0.0, reorder: float = 0.0, seed: int = 0) -> None:
        for name, p in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability, got {p}")
        self.loss, self.duplicate, self.reorder = float(loss), float(duplicate), float(reorder)
        self._rng = np.random.default_rng(seed)
        self._lock = threading.Lock()
        self._members: list[MemoryBus] = []
        self._group: dict[str, int] = {}
        self._held: dict[str, list[bytes]] = {}
        self.lost = self.duplicated = self.reordered = 0

    def connect(self, name: str) -> MemoryBus:
        bus = MemoryBus(self, str(name))
        with self._lock:
            self._members.append(bus)
        return bus

    def partition(self, *groups) -> None:
        """Only members named in the same group hear each other (unnamed: group 0)."""
        with self._lock:
            self._group = {str(n): k + 1 for k, g in enumerate(groups) for n in g}

    def heal(self) -> None:
        with self._lock:
            self._group = {}

    def _leave(self, bus: MemoryBus) -> None:
        with self._lock:
            if bus in self._members:
                self._members.remove(bus)

    def _deliver(self, src: MemoryBus, data: bytes) -> None:
        with self._lock:
            g = self._group.get(src.name, 0)
            for dst in self._members:
                if dst is src or dst.closed or self._group.get(dst.name, 0) != g:
                    continue
                if self._rng.random() < self.loss:
                    self.lost += 1
                    continue
                copies = [data, data] if self._rng.random() < self.duplicate else [data]
                self.duplicated += len(copies) - 1
                held = self._held.setdefault(dst.name, [])
                if self._rng.random() < self.reorder:
                    held.extend(copies)  # arrives after the next message to this member
                    self.reordered += 1
                    continue
                dst.inbox.extend(copies)
                dst.inbox.extend(held)
                held.clear()
