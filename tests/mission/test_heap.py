"""The collector off the control path (issue 13): the objects alive when the stream starts are
frozen out of every collection until it stops, and freed normally after."""

from __future__ import annotations

import gc
import weakref

import pytest

from companion.mission.heap import HeapFreeze
from companion.mission.tick import ControlTick


class _Cycle:
    def __init__(self) -> None:
        self.me = self


@pytest.fixture
def thawed():
    gc.unfreeze()
    yield
    gc.unfreeze()


def _tick() -> ControlTick:
    return ControlTick(object(), converged_m=0.3, on_breach=lambda b: None, say_event=lambda kind, msg: None)


def test_streaming_freezes_the_heap_and_stopping_thaws_it(thawed):
    tick = _tick()
    garbage = _Cycle()
    ref = weakref.ref(garbage)
    del garbage                       # unreachable, but only a collection frees a cycle
    tick.start_streaming()
    assert tick.streaming and gc.get_freeze_count() > 1000 and tick.heap.frozen == gc.get_freeze_count()
    gc.collect()
    assert ref() is not None          # frozen: no collection scans it while streaming
    young = _Cycle()
    young_ref = weakref.ref(young)
    del young
    gc.collect()
    assert young_ref() is None        # what the flight makes is still collected
    tick.stop_streaming()
    assert gc.get_freeze_count() == 0 and not tick.heap.active
    gc.collect()
    assert ref() is None              # given back: freed by the next collection


def test_freeze_and_thaw_are_idempotent(thawed):
    heap = HeapFreeze()
    heap.thaw()                       # nothing frozen: nothing to do
    assert gc.get_freeze_count() == 0
    heap.freeze()
    n = gc.get_freeze_count()
    _keep = [object() for _ in range(10)] + [[] for _ in range(100)]
    heap.freeze()                     # the second call freezes nothing more
    assert gc.get_freeze_count() == n and heap.active
    heap.thaw()
    heap.thaw()
    assert gc.get_freeze_count() == 0 and not heap.active


def test_a_stopped_control_loop_thaws_the_heap(thawed):
    tick = _tick()
    tick.start_streaming()
    tick._stopped_by(RuntimeError("boom"))
    assert gc.get_freeze_count() == 0 and not tick.streaming
