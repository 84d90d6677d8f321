"""``sitl-stub --live``: the simulated vehicle's truth to Foxglove over WebSocket (issue 16).

The stub does not import the companion; this publisher uses ``foxglove-sdk`` directly. The
server's loop takes a snapshot of the simulation ``rate_hz`` times a wall second (a few tuple
copies: ``LiveSampler.sample``), hands it through a bounded queue (dropped when full: the
simulation never waits) to a thread that encodes and publishes:

* ``/tf``             foxglove.FrameTransforms, ``world`` (z up) -> ``ned``, once a second
* ``/stub/pose``      foxglove.PoseInFrame, true position and attitude (frame ``ned``)
* ``/stub/attitude``  JSON ``sitl_stub.Attitude``: roll, pitch, yaw (rad), body rates p, q, r (rad/s)
* ``/stub/motors``    JSON ``sitl_stub.Motors``: the four lagged motor outputs 0..1, thrust setpoint
* ``/stub/mode``      JSON ``sitl_stub.Mode``: PX4 mode name, armed, landed (at each change)
"""

from __future__ import annotations

import json
import math
import queue
import threading
import time

import foxglove
from foxglove import channels as fc
from foxglove import messages as fm

from mavwire.bind import check_bind
from mavwire.errors import InputError

__all__ = ["LiveSampler", "check_bind", "DEFAULT_PORT", "TOPICS"]

DEFAULT_PORT = 8766  # Foxglove's 8765 is the companion's
RATE_HZ = 30.0
TOPICS = {"/tf": "foxglove.FrameTransforms", "/stub/pose": "foxglove.PoseInFrame",
          "/stub/attitude": "sitl_stub.Attitude", "/stub/motors": "sitl_stub.Motors", "/stub/mode": "sitl_stub.Mode"}
_S = math.sqrt(0.5)


def _schema(name: str, props: dict) -> foxglove.Schema:
    body = {"title": name, "type": "object", "properties": props}
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(body).encode())


def _rpy(q) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, ZYX) of a Hamilton [w, x, y, z] quaternion body FRD -> NED."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


class LiveSampler:
    """A WebSocket server on ``host:port`` and its publisher thread; ``sample(sim)`` from the
    server's loop, ``stop()`` at the end."""

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, queue_size: int = 8) -> None:
        host, port = check_bind(host, port)
        self.context = foxglove.Context()
        c = self.context
        num = {"type": "number"}
        self._tf = fc.FrameTransformsChannel("/tf", context=c)
        self._pose = fc.PoseInFrameChannel("/stub/pose", context=c)
        self._att = foxglove.Channel("/stub/attitude", context=c, message_encoding="json", schema=_schema(
            "sitl_stub.Attitude", {k: num for k in ("roll", "pitch", "yaw", "p", "q", "r")}))
        self._motors = foxglove.Channel("/stub/motors", context=c, message_encoding="json", schema=_schema(
            "sitl_stub.Motors", {"motors": {"type": "array", "items": num}, "thrust_sp": num}))
        self._mode = foxglove.Channel("/stub/mode", context=c, message_encoding="json", schema=_schema(
            "sitl_stub.Mode", {"mode": {"type": "string"}, "armed": {"type": "boolean"}, "landed": {"type": "boolean"}}))
        try:
            self._server = foxglove.start_server(name="sitl-stub", host=host, port=port, context=c)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types (port taken, ...)
            raise InputError(f"--live-port {port}: cannot serve on {host} ({exc})") from None
        self.host = host
        self.dropped = 0
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._last_mode = None
        self._next_tf = 0.0
        self._thread = threading.Thread(target=self._run, name="stub-live", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return self._server.port

    def sample(self, sim) -> None:
        """Snapshot the simulation now (cheap); never waits."""
        pos, _vel, q, rates = sim.dyn.state()
        ap = sim.autopilot
        snap = (sim.time_s, pos, q, rates, sim.dyn.motor_outputs(), float(sim.thrust_sp), str(ap.mode),
                bool(ap.armed), bool(ap.landed))
        try:
            self._queue.put_nowait(snap)
        except queue.Full:
            self.dropped += 1

    def _run(self) -> None:
        while True:
            snap = self._queue.get()
            if snap is None:
                return
            try:
                self._publish(*snap)
            except Exception:  # noqa: BLE001 - the view must never stop the vehicle
                pass

    def _publish(self, t, pos, q, rates, motors, thrust_sp, mode, armed, landed) -> None:
        ns = max(0, int(round(t * 1e9)))
        stamp = fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)
        if t >= self._next_tf:
            self._next_tf = t + 1.0
            self._tf.log(fm.FrameTransforms(transforms=[fm.FrameTransform(
                timestamp=stamp, parent_frame_id="world", child_frame_id="ned",
                translation=fm.Vector3(x=0.0, y=0.0, z=0.0), rotation=fm.Quaternion(w=0.0, x=_S, y=_S, z=0.0))]), log_time=ns)
        pose = fm.Pose(position=fm.Vector3(x=pos[0], y=pos[1], z=pos[2]),
                       orientation=fm.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3]))
        self._pose.log(fm.PoseInFrame(timestamp=stamp, frame_id="ned", pose=pose), log_time=ns)
        roll, pitch, yaw = _rpy(q)
        self._att.log({"roll": roll, "pitch": pitch, "yaw": yaw, "p": rates[0], "q": rates[1], "r": rates[2]}, log_time=ns)
        self._motors.log({"motors": list(motors), "thrust_sp": thrust_sp}, log_time=ns)
        m = (mode, armed, landed)
        if m != self._last_mode:
            self._last_mode = m
            self._mode.log({"mode": mode, "armed": armed, "landed": landed}, log_time=ns)

    def stop(self) -> None:
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(2.0)
        if self._server is not None:
            self._server.stop()
            self._server = None


async def sample_forever(sampler: LiveSampler, sim, rate_hz: float = RATE_HZ) -> None:
    """The loop's side: ``sampler.sample(sim)`` every 1 / ``rate_hz`` wall seconds."""
    import asyncio

    period = 1.0 / rate_hz
    while True:
        sampler.sample(sim)
        await asyncio.sleep(period)
