"""The ``live`` case of ``companion bench latency`` (issue 16): the thesis flight with
``companion run --live`` and a Foxglove viewer subscribed to every channel, beside the same
flight without it. Goals: the live view costs <= 10 % of the CPU per survey tick and does not
widen the setpoint gaps (p99.9 and max no worse than without it, within the noise of one pose
period)."""

from __future__ import annotations

import socket
import threading
import time

from testkit.foxglove_client import FoxgloveClient

__all__ = ["live_case", "Viewer", "live_goal_lines", "CPU_GOAL"]

CPU_GOAL = 0.10


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Viewer:
    """A viewer thread: connects to ``ws://127.0.0.1:port`` as soon as it serves, subscribes to
    every channel, counts what arrives until ``close()`` (returns the count)."""

    def __init__(self, port: int, connect_timeout_s: float = 60.0) -> None:
        self.port, self.timeout_s = port, connect_timeout_s
        self.client: FoxgloveClient | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="bench-live-viewer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        end = time.monotonic() + self.timeout_s
        while self.client is None and not self._stop.is_set() and time.monotonic() < end:
            try:
                self.client = FoxgloveClient(f"ws://127.0.0.1:{self.port}", timeout_s=2.0)
            except OSError:
                time.sleep(0.05)
        if self.client is None:
            return
        try:
            self.client.wait_for(lambda: len(self.client.topics()) > 0, 10.0)
            self.client.pump(0.2)  # every channel advertised
            self.client.subscribe_all()
            while not self._stop.is_set():
                self.client.pump(0.2)
        except Exception:  # noqa: BLE001 - the flight ended and the server closed
            return

    def close(self) -> int:
        self._stop.set()
        self._thread.join(5.0)
        if self.client is None:
            return 0
        try:
            self.client.close()
        except Exception:  # noqa: BLE001
            pass
        return self.client.count()


def live_case(case_type, scenario: dict):
    """``Case`` ``live``: ``scenario`` flown with ``--live`` on a free port and a ``Viewer``."""
    port = _free_tcp_port()
    return case_type("live", scenario, extra={"args": ["--live", "--live-port", str(port)],
                                              "viewer": lambda: Viewer(port)})


def live_goal_lines(rows: list[dict]) -> list[str]:
    """The live view's cost: CPU per survey tick and setpoint gaps of ``live`` vs ``thesis``."""
    out = []
    for backend in sorted({r["backend"] for r in rows if r["case"] == "live"}):
        live = next(r for r in rows if r["case"] == "live" and r["backend"] == backend)
        base = next((r for r in rows if r["case"] == "thesis" and r["backend"] == backend), None)
        msgs = live.get("viewer_msgs", 0)
        if base is None or not base.get("cpu_tick_us") or not live.get("cpu_tick_us"):
            out.append(f"live view CPU per tick, {backend}: n/a (fly --case thesis --case live; viewer got {msgs} messages)")
            continue
        extra = live["cpu_tick_us"] / base["cpu_tick_us"] - 1.0
        out.append(f"live view CPU per survey tick, {backend}: {live['cpu_tick_us']:.0f} us vs {base['cpu_tick_us']:.0f} us "
                   f"without: {extra * 100:+.1f} % (goal <= {CPU_GOAL * 100:.0f} %) {'met' if extra <= CPU_GOAL else 'MISSED'}"
                   f"; viewer received {msgs} messages")
        for k, label in (("gap_p99_9", "gap p99.9"), ("survey_gap_max", "gap max over the survey")):
            a, b = live.get(k), base.get(k)
            if a is not None and b is not None:
                out.append(f"live view setpoint {label}, {backend}: {a:.2f} vs {b:.2f} pose periods "
                           f"without {'met' if a <= b + 1.0 else 'MISSED'} (goal: within one pose period)")
    return out
