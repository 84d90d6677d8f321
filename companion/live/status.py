"""The live status line of ``companion run`` (issue 16): a reader of shared state, never on the
control path.

``status_text(state, phase, link)`` is the line: mission phase, survey time left, waypoints,
tracking error now and RMSE so far, score so far, link health, failsafe. ``StatusLine(read)``
shows ``read()`` a few times a second: on a terminal as a ``rich`` live line at the bottom
(what is printed meanwhile scrolls above it), otherwise as a plain line every
``plain_period_s`` when it changed. ``read`` runs in rich's refresh thread (or ours); it only
reads: the ``LiveState`` the log's consumer thread replaced last, the mission's state enum,
the vehicle's link ages.
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass
from typing import Callable, TextIO

from rich.console import Console
from rich.live import Live
from rich.text import Text

from companion.logs.live_state import LiveState

__all__ = ["LinkHealth", "status_text", "StatusLine", "REFRESH_HZ", "PLAIN_PERIOD_S", "STALE_S"]

REFRESH_HZ = 4.0
PLAIN_PERIOD_S = 5.0
STALE_S = 0.5  # a pose or heartbeat older than this is shown as stale


@dataclass(frozen=True)
class LinkHealth:
    pose_age_s: float
    heartbeat_age_s: float


def _f(v, fmt: str, unit: str = "") -> str:
    return "-" if v is None else f"{format(v, fmt)}{unit}"


def _age(v: float) -> str:
    return "never" if v == float("inf") else f"{v:.1f}s"


def status_text(s: LiveState, phase: str | None = None, link: LinkHealth | None = None) -> str:
    """One line: ``phase | [FAILSAFE] | survey left | wp | err now / RMSE | score | link | no failsafe``
    (a failsafe comes second, so a narrow terminal still shows it)."""
    parts = [f"{phase or s.phase}"]
    if s.failsafes:
        parts.append(f"FAILSAFE x{s.failsafes}: {s.last_failsafe}")
    if s.survey_left_s is not None:
        parts.append(f"survey {s.survey_time_s:.0f}s, {s.survey_left_s:.0f}s left")
    parts.append(f"wp {s.waypoints}")
    parts.append(f"err {_f(s.error_m, '.3f', ' m')} rmse {_f(s.rmse_m, '.3f', ' m')}")
    parts.append(f"score {_f(s.score_total, '.3f')}")
    if link is not None:
        ok = link.pose_age_s <= STALE_S and link.heartbeat_age_s <= 2 * STALE_S + 1.0
        parts.append("link ok" if ok else f"link STALE (pose {_age(link.pose_age_s)}, hb {_age(link.heartbeat_age_s)})")
    if not s.failsafes:
        parts.append("no failsafe")
    return " | ".join(parts)


class _Line:
    def __init__(self, read: Callable[[], str]) -> None:
        self.read = read

    def __rich__(self) -> Text:
        return Text(self.read(), no_wrap=True, overflow="ellipsis")


class StatusLine:
    """Shows ``read()`` while running (``start``/``stop`` or a ``with`` block); see module doc.
    ``tty`` None: whether ``stream`` (default stdout) is a terminal."""

    def __init__(self, read: Callable[[], str], *, stream: TextIO | None = None, tty: bool | None = None,
                 refresh_hz: float = REFRESH_HZ, plain_period_s: float = PLAIN_PERIOD_S) -> None:
        self.read = read
        self.stream = stream if stream is not None else sys.stdout
        self.tty = self.stream.isatty() if tty is None else tty
        self.refresh_hz = refresh_hz
        self.plain_period_s = plain_period_s
        self._live: Live | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.lines = 0  # plain lines printed

    def start(self) -> "StatusLine":
        if self.tty:
            console = Console(file=self.stream, force_terminal=True)
            self._live = Live(_Line(self._safe_read), console=console, refresh_per_second=self.refresh_hz,
                              transient=True, redirect_stdout=True, redirect_stderr=False)
            self._live.start()
        else:
            self._thread = threading.Thread(target=self._plain, name="status-line", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        if self._live is not None:
            self._live.stop()
            self._live = None
        if self._thread is not None:
            self._stop.set()
            self._thread.join(2.0)
            self._thread = None

    def __enter__(self) -> "StatusLine":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _safe_read(self) -> str:
        try:
            return self.read()
        except Exception as exc:  # noqa: BLE001 - a display problem must never reach the flight
            return f"status unavailable ({type(exc).__name__})"

    def _plain(self) -> None:
        last = None
        while not self._stop.wait(self.plain_period_s):
            line = self._safe_read()
            if line != last:
                last = line
                print(f"status: {line}", file=self.stream, flush=True)
                self.lines += 1
