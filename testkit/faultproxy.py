"""A UDP fault proxy between a companion and an autopilot on the loopback, for tests and benches.

The proxy listens on a free loopback port (``proxy.url`` is what the companion sends to,
``udpout://127.0.0.1:P``) and forwards every datagram to the autopilot (``upstream``) from a
socket of its own; what comes back is forwarded to the address the companion's last datagram
came from. In each direction (``"up"`` companion -> autopilot, ``"down"`` autopilot ->
companion) a ``LinkFaults`` decides, with a seeded ``random.Random`` per direction, whether a
datagram is lost, how long it is delayed (``delay_s`` plus uniform jitter in
``[0, jitter_s]``), whether it is duplicated (the copy gets its own delay) and whether it is
held back and sent after the next datagram of that direction (reordering; a held datagram is
released after ``reorder_hold_s`` at the latest). ``blackout(direction, seconds)`` drops every
datagram of one direction for a wall-time window. Everything is counted in ``counters``.

Times are wall seconds. To model a link of a vehicle simulated at ``speed`` x real time, divide
vehicle-time delays by the speed (``LinkFaults.scaled``): 30 ms of jitter on a vehicle flown at
50x is 0.6 ms of wall time.

One thread runs the proxy (``select`` with microsecond timeouts, so sub-millisecond delays are
honoured); it stops on ``stop()``, on leaving the ``with`` block, or by itself after
``lifetime_s``. ``tap(direction, data)`` (optional) sees every datagram received, before any
fault (e.g. a spoofer recording genuine frames to replay); ``inject(direction, data)`` sends a
datagram of one's own into a direction, as if it came over the link (counted ``injected``).
"""

from __future__ import annotations

import collections
import heapq
import itertools
import random
import select
import socket
import threading
import time
from dataclasses import dataclass, replace
from typing import Callable

__all__ = ["LinkFaults", "FaultProxy", "DIRECTIONS"]

DIRECTIONS = ("up", "down")
_MAX_DATAGRAM = 65535


@dataclass(frozen=True)
class LinkFaults:
    """Faults of one direction (probabilities 0..1, times in wall seconds)."""

    loss: float = 0.0
    delay_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    reorder_hold_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"LinkFaults.{name} must be within 0..1, got {v!r}")
        for name in ("delay_s", "jitter_s", "reorder_hold_s"):
            v = getattr(self, name)
            if not 0.0 <= v <= 60.0:
                raise ValueError(f"LinkFaults.{name} must be within 0..60 s, got {v!r}")

    def scaled(self, speed: float) -> "LinkFaults":
        """The same faults with times given in vehicle seconds, for a vehicle at ``speed`` x."""
        return replace(self, delay_s=self.delay_s / speed, jitter_s=self.jitter_s / speed,
                       reorder_hold_s=self.reorder_hold_s / speed)

    @property
    def clean(self) -> bool:
        return self == LinkFaults()

    def describe(self) -> str:
        parts = []
        if self.loss:
            parts.append(f"{self.loss:.0%} loss")
        if self.delay_s:
            parts.append(f"{self.delay_s * 1e3:.3g} ms delay")
        if self.jitter_s:
            parts.append(f"{self.jitter_s * 1e3:.3g} ms jitter")
        if self.duplicate:
            parts.append(f"{self.duplicate:.0%} dup")
        if self.reorder:
            parts.append(f"{self.reorder:.0%} reorder")
        return ", ".join(parts) or "none"


class FaultProxy:
    """See the module docstring. ``with FaultProxy(("127.0.0.1", stub_port), ...) as proxy:``."""

    def __init__(self, upstream: tuple[str, int], up: LinkFaults | None = None,
                 down: LinkFaults | None = None, *, seed: int = 0, lifetime_s: float = 600.0,
                 tap: Callable[[str, bytes], None] | None = None, host: str = "127.0.0.1"):
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise ValueError("the fault proxy only listens on the loopback")
        if not 0.0 < lifetime_s <= 3600.0:
            raise ValueError("lifetime_s must be within (0, 3600]")
        self.upstream = (upstream[0], int(upstream[1]))
        self.faults = {"up": up or LinkFaults(), "down": down or LinkFaults()}
        self._rng = {"up": random.Random(f"{seed}-up"), "down": random.Random(f"{seed}-down")}
        self.lifetime_s = lifetime_s
        self.tap = tap
        self.counters: dict[str, collections.Counter[str]] = {
            d: collections.Counter() for d in DIRECTIONS}
        self.blackouts: list[dict] = []  # {"direction", "start", "end"} in time.time()
        self.client: tuple[str, int] | None = None  # the companion's address, once heard
        self.client_heard = threading.Event()
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for s in (self._front, self._back):
            s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 21)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 21)
        self._front.bind((host, 0))
        self._back.bind((host, 0))
        self._front.setblocking(False)
        self._back.setblocking(False)
        self.port = self._front.getsockname()[1]
        self.url = f"udpout://127.0.0.1:{self.port}"
        self._heap: list = []  # (due monotonic, seq, direction, data)
        self._seq = itertools.count()
        self._held: dict[str, tuple[float, bytes] | None] = {"up": None, "down": None}
        self._blackout_until = {"up": 0.0, "down": 0.0}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._wake_r, self._wake_w = socket.socketpair()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ control
    def start(self) -> "FaultProxy":
        self._t_end = time.monotonic() + self.lifetime_s
        self._thread = threading.Thread(target=self._run, name="fault-proxy", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop forwarding (datagrams still delayed are dropped and counted) and close."""
        self._stop.set()
        try:
            self._wake_w.send(b"x")
        except OSError:
            pass
        if self._thread is not None:
            self._thread.join(5.0)
        for s in (self._front, self._back, self._wake_r, self._wake_w):
            s.close()

    def __enter__(self) -> "FaultProxy":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def set_faults(self, direction: str, faults: LinkFaults) -> None:
        """Change the faults of one direction from now on."""
        self._check(direction)
        self.faults[direction] = faults

    def blackout(self, direction: str, duration_s: float) -> dict:
        """Drop every datagram of ``direction`` for the next ``duration_s`` wall seconds.

        Returns the record ``{"direction", "start", "end"}`` (``time.time()`` seconds; it
        stays in ``blackouts``) so a test can measure what happened after the start.
        """
        self._check(direction)
        if not 0.0 < duration_s <= 600.0:
            raise ValueError("blackout duration must be within (0, 600] s")
        now_m, now = time.monotonic(), time.time()
        with self._lock:
            self._blackout_until[direction] = now_m + duration_s
        rec = {"direction": direction, "start": now, "end": now + duration_s}
        self.blackouts.append(rec)
        return rec

    def inject(self, direction: str, data: bytes) -> bool:
        """Send ``data`` into ``direction`` now, as if it came over the link."""
        self._check(direction)
        ok = self._send(direction, bytes(data))
        with self._lock:
            self.counters[direction]["injected" if ok else "inject_failed"] += 1
        return ok

    def snapshot(self) -> dict[str, dict[str, int]]:
        """A copy of the counters per direction."""
        with self._lock:
            return {d: dict(c) for d, c in self.counters.items()}

    @staticmethod
    def _check(direction: str) -> None:
        if direction not in DIRECTIONS:
            raise ValueError(f"direction must be 'up' or 'down', got {direction!r}")

    # ------------------------------------------------------------------ the thread
    def _send(self, direction: str, data: bytes) -> bool:
        try:
            if direction == "up":
                self._back.sendto(data, self.upstream)
            elif self.client is not None:
                self._front.sendto(data, self.client)
            else:
                return False
        except OSError:
            return False
        return True

    def _schedule(self, direction: str, data: bytes, now: float) -> float | None:
        """Queue ``data`` with its faults; returns when it goes out (None: not queued)."""
        f = self.faults[direction]
        rng = self._rng[direction]
        c = self.counters[direction]
        if now < self._blackout_until[direction]:
            c["dropped_blackout"] += 1
            return None
        if f.loss and rng.random() < f.loss:
            c["dropped_loss"] += 1
            return None
        last_due = None
        copies = 2 if f.duplicate and rng.random() < f.duplicate else 1
        if copies == 2:
            c["duplicated"] += 1
        for _ in range(copies):
            delay = f.delay_s + (rng.uniform(0.0, f.jitter_s) if f.jitter_s else 0.0)
            if delay > 0.0:
                c["delayed"] += 1
            due = now + delay
            if f.reorder and self._held[direction] is None and rng.random() < f.reorder:
                self._held[direction] = (now + f.reorder_hold_s, data)
                c["reordered"] += 1
                continue
            heapq.heappush(self._heap, (due, next(self._seq), direction, data))
            last_due = due if last_due is None else max(last_due, due)
        return last_due

    def _release_held(self, direction: str, now: float, after: float | None = None) -> None:
        """Send the held datagram once its hold time is over, or right after ``after``."""
        held = self._held[direction]
        if held is not None and (after is not None or now >= held[0]):
            self._held[direction] = None
            due = now if after is None else after + 1e-6
            heapq.heappush(self._heap, (due, next(self._seq), direction, held[1]))

    def _run(self) -> None:
        socks = [self._front, self._back, self._wake_r]
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= self._t_end:
                break
            timeout = min(0.05, self._t_end - now)
            if self._heap:
                timeout = min(timeout, max(0.0, self._heap[0][0] - now))
            for held in self._held.values():
                if held is not None:
                    timeout = min(timeout, max(0.0, held[0] - now))
            try:
                ready, _, _ = select.select(socks, [], [], timeout)
            except (OSError, ValueError):
                break
            now = time.monotonic()
            with self._lock:
                for sock in ready:
                    if sock is self._wake_r:
                        continue
                    direction = "up" if sock is self._front else "down"
                    for _ in range(256):  # drain, bounded
                        try:
                            data, addr = sock.recvfrom(_MAX_DATAGRAM)
                        except (BlockingIOError, InterruptedError):
                            break
                        except OSError:
                            break
                        if direction == "up":
                            if self.client != addr:
                                self.client = addr
                                self.client_heard.set()
                        elif addr != self.upstream:
                            self.counters["down"]["foreign_source"] += 1
                            continue
                        self.counters[direction]["received"] += 1
                        if self.tap is not None:
                            try:
                                self.tap(direction, data)
                            except Exception:  # noqa: BLE001 - a tap must not stop the link
                                self.counters[direction]["tap_errors"] += 1
                        had_held = self._held[direction] is not None
                        due = self._schedule(direction, data, now)
                        if had_held and due is not None:  # the held one goes out after it
                            self._release_held(direction, now, after=due)
                for d in DIRECTIONS:
                    self._release_held(d, now)
                while self._heap and self._heap[0][0] <= now:
                    _, _, d, data = heapq.heappop(self._heap)
                    ok = self._send(d, data)
                    self.counters[d]["forwarded" if ok else "send_failed"] += 1
        with self._lock:
            for _, _, d, _ in self._heap:
                self.counters[d]["dropped_at_stop"] += 1
            self._heap.clear()
