"""The collector kept off the control path while setpoints stream (issue 13).

A full (generation-2) collection scans every tracked object: ~53 000 after the companion's
imports, 15-16 ms of CPU here, ten times that on a Pi-class core, and nothing answers a pose
meanwhile. ``HeapFreeze.freeze()`` (``gc.freeze``, O(1)) moves every object alive when the stream
starts into the collector's permanent generation, so the collections during the flight scan
only what the flight made; ``thaw()`` (``gc.unfreeze``) gives them back when the stream stops,
so a process that flies many times (the tests) still frees its garbage.
"""

from __future__ import annotations

import gc

__all__ = ["HeapFreeze"]


class HeapFreeze:
    """``freeze()`` / ``thaw()`` of the collector's heap, each idempotent; ``frozen`` is the
    number of objects ``freeze`` took out (``gc.get_freeze_count``)."""

    def __init__(self) -> None:
        self.active = False
        self.frozen = 0

    def freeze(self) -> None:
        if not self.active:
            gc.freeze()
            self.active = True
            self.frozen = gc.get_freeze_count()

    def thaw(self) -> None:
        if self.active:
            gc.unfreeze()
            self.active = False
