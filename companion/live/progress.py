"""Progress bars on long commands (``bench *``, ``plan`` on a large map, ``report``), issue 16.

``track(items, description, total=None)`` yields the items of ``items``; when standard error
is a terminal it draws a ``rich.progress`` bar there (count, elapsed, time left), otherwise it
draws nothing, so piped output and the benches' tables on stdout are unchanged.
``steps(description, total)`` is the same for work that is not a loop (``advance()`` per step),
``bar(description, total)`` the same without a ``with`` block.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from typing import Iterable, Iterator, TextIO, TypeVar

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

__all__ = ["track", "steps", "bar", "is_terminal"]

T = TypeVar("T")


def is_terminal(stream: TextIO | None = None) -> bool:
    s = sys.stderr if stream is None else stream
    try:
        return bool(s.isatty())
    except (AttributeError, ValueError):
        return False


def _progress(stream: TextIO) -> Progress:
    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    TextColumn("left"), TimeRemainingColumn(), console=Console(file=stream, force_terminal=True),
                    transient=True)


def track(items: Iterable[T], description: str, total: int | None = None, *, stream: TextIO | None = None,
          tty: bool | None = None) -> Iterator[T]:
    """``items``, with a bar on a terminal (``total`` defaults to ``len(items)``)."""
    s = sys.stderr if stream is None else stream
    if not (is_terminal(s) if tty is None else tty):
        yield from items
        return
    if total is None:
        try:
            total = len(items)  # type: ignore[arg-type]
        except TypeError:
            total = None
    with _progress(s) as p:
        task = p.add_task(description, total=total)
        for item in items:
            yield item
            p.advance(task)


class _Steps:
    def __init__(self, progress: Progress | None, task, total: int | None = None, own: bool = False) -> None:
        self._p, self._task, self.total, self._own = progress, task, total, own
        self.done = 0

    @property
    def live(self) -> bool:
        """True while a bar is drawn."""
        return self._p is not None

    def advance(self, n: int = 1, description: str | None = None) -> None:
        self.done += n
        if self._p is not None:
            self._p.update(self._task, advance=n, **({"description": description} if description else {}))
            if self._own and self.total is not None and self.done >= self.total:
                self.close()

    def set(self, done: int, description: str | None = None) -> None:
        """Jump to ``done`` steps (a measure that grows, e.g. metres planned)."""
        self.advance(max(0, int(done) - self.done), description)

    def close(self) -> None:
        if self._own and self._p is not None:
            self._p.stop()
            self._p = None


def bar(description: str, total: int, *, stream: TextIO | None = None, tty: bool | None = None) -> _Steps:
    """``steps`` without a ``with`` block, for work spread over a function (``advance()`` per
    step; the bar goes when ``total`` steps are done, or at ``close()``)."""
    s = sys.stderr if stream is None else stream
    if not (is_terminal(s) if tty is None else tty):
        return _Steps(None, None, total)
    p = _progress(s)
    p.start()
    return _Steps(p, p.add_task(description, total=total), total, own=True)


@contextmanager
def steps(description: str, total: int, *, stream: TextIO | None = None, tty: bool | None = None):
    """A bar of ``total`` steps (``advance()`` each) on a terminal; nothing drawn otherwise."""
    s = sys.stderr if stream is None else stream
    if not (is_terminal(s) if tty is None else tty):
        yield _Steps(None, None)
        return
    with _progress(s) as p:
        yield _Steps(p, p.add_task(description, total=total))
