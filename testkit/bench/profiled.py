"""``python -m testkit.bench.profiled [--pstats FILE] companion-args...``: ``companion``, threads named.

For ``companion bench latency``: every Python thread gets its name as its OS thread name
(``prctl(PR_SET_NAME)``, the first 15 bytes), so ``/proc/<pid>/task/<tid>/comm`` tells the
event loop, the survey worker, the log writer and the status line apart (the per-thread CPU
breakdown). With ``--pstats FILE`` (``bench latency --profile``) the main thread (the event
loop, where the control tick runs) runs under ``cProfile`` over the survey (timed by its own CPU, ``time.thread_time``) and its statistics
are written to ``FILE`` at exit. With ``--gclog FILE`` every garbage collection is written to
``FILE`` at exit, one JSON line each: ``{"t": monotonic s at its start, "gen": generation,
"wall_ms": ..., "cpu_ms": the collecting thread's CPU, "thread": its name}``. With
``--no-gc-freeze`` the control tick does not freeze the heap while streaming (``mission.heap``;
to measure what the freeze does).
Bench-only: nothing of the companion imports this.
"""

from __future__ import annotations

import cProfile
import ctypes
import ctypes.util
import gc
import json
import sys
import threading
import time

_PR_SET_NAME = 15


def _name_os_thread(name: str) -> None:
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_NAME, name.encode()[:15], 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux: names stay as they are
        pass


def _install_thread_names() -> None:
    original = threading.Thread.run

    def run(self: threading.Thread) -> None:
        _name_os_thread(self.name)
        original(self)

    threading.Thread.run = run  # type: ignore[method-assign]


class GcLog:
    """Every collection's start, generation, wall and thread-CPU duration (``gc.callbacks``)."""

    def __init__(self) -> None:
        self.rows: list[dict] = []
        self._start: dict[int, tuple[float, float]] = {}

    def __call__(self, phase: str, info: dict) -> None:
        tid = threading.get_ident()
        if phase == "start":
            self._start[tid] = (time.monotonic(), time.thread_time())
        elif tid in self._start:
            t0, c0 = self._start.pop(tid)
            self.rows.append({"t": t0, "gen": info.get("generation"), "wall_ms": (time.monotonic() - t0) * 1e3,
                              "cpu_ms": (time.thread_time() - c0) * 1e3,
                              "thread": threading.current_thread().name})

    def write(self, path: str) -> None:
        with open(path, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in self.rows)


def main(argv: list[str]) -> int:
    out = gclog_path = None
    while argv[:1] in (["--pstats"], ["--gclog"], ["--no-gc-freeze"]) and len(argv) >= 2:
        if argv[0] == "--no-gc-freeze":
            from companion.mission.heap import HeapFreeze

            HeapFreeze.freeze = lambda self: None  # type: ignore[method-assign]
            argv = argv[1:]
            continue
        if argv[0] == "--pstats":
            out = argv[1]
        else:
            gclog_path = argv[1]
        argv = argv[2:]
    if gclog_path is not None:
        gclog = GcLog()
        gc.callbacks.append(gclog)
        try:
            return _run(argv, out)
        finally:
            gclog.write(gclog_path)
    return _run(argv, out)


def _run(argv: list[str], out: str | None) -> int:
    _install_thread_names()
    _name_os_thread("event-loop")
    from companion.cli.main import main as companion_main

    if out is None:
        return companion_main(argv)
    prof = cProfile.Profile(time.thread_time)  # CPU of this thread, not wall (waits excluded)
    _profile_survey(prof)
    try:
        return companion_main(argv)
    finally:
        prof.disable()
        prof.dump_stats(out)


def _profile_survey(prof: cProfile.Profile) -> None:
    """Profile the event loop from the first surveying tick to the first one after it that is
    not (the survey alone: the free-running start and the landing left out)."""
    from companion.mission.tick import ControlTick

    original, state = ControlTick.on_pose, {"on": False, "done": False}

    def on_pose(self, pose) -> None:
        if not state["done"] and self.surveying != state["on"]:
            state["on"] = self.surveying
            if self.surveying:
                prof.enable()
            else:
                prof.disable()
                state["done"] = True
        original(self, pose)

    ControlTick.on_pose = on_pose  # type: ignore[method-assign]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(sys.argv[1:]))
