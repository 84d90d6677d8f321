"""The flight's Foxglove channels, one set for the MCAP log and the live view (issue 16).

``FlightChannels(context)`` declares every channel on one ``foxglove.Context``: whatever sinks
the context has (the ``flight.mcap`` writer, the live WebSocket server, both) receive the same
channels with the same schemas. Message builders turn numpy/plain values into Foxglove's own
messages. Frames: ``ned`` (x north, y east, z down, local NED metres) under ``world`` (z up:
x east, y north), published on ``/tf`` so the 3D panel shows the vehicle above the ground.
The live view has its own context (the WebSocket server's) with the same channels, so the
per-tick ones can reach it at a limited rate while the log keeps every message.
"""

from __future__ import annotations

import json
import math
import time

import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm

from companion.logs.tick_wire import SETPOINT, TICKS_SCHEMA_NAME, TRACKING_ERROR, ticks_descriptor

__all__ = ["FlightChannels", "TOPICS", "RATE_LIMITED", "LIVE_RATE_HZ", "FRAME", "WORLD", "stamp", "to_ns", "pose_msg", "grid_msg", "line_entity",
           "log_level"]

FRAME = "ned"
WORLD = "world"
TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/vehicle/pose": "foxglove.PoseInFrame",
    "/setpoint/attitude": "foxglove.PoseInFrame",
    "/setpoint": "companion.Setpoint",
    "/tracking/error": "companion.TrackingError",
    "/companion/tick": "companion.Ticks",
    "/vehicle/path": "foxglove.SceneUpdate",
    "/planner/waypoints": "foxglove.SceneUpdate",
    "/planner/spline": "foxglove.SceneUpdate",
    "/sensor/footprint": "foxglove.SceneUpdate",
    "/map": "foxglove.Grid",
    "/map/residual": "foxglove.Grid",
    "/score": "companion.Score",
    "/mission/phase": "companion.Phase",
    "/events": "foxglove.Log",
    "/failsafes": "foxglove.Log",
}
#: what every tick (or more) publishes: to the live view at most LIVE_RATE_HZ each (the log gets all)
RATE_LIMITED = ("pose", "attitude", "setpoint", "error", "footprint")
LIVE_RATE_HZ = 30.0
_S = math.sqrt(0.5)
NED_IN_WORLD = (0.0, _S, _S, 0.0)  # [w, x, y, z]: 180 deg about (1, 1, 0)/sqrt 2 (N->y, E->x, D->-z)
_LEVELS = {"failsafe": fm.LogLevel.Error, "log_error": fm.LogLevel.Error, "error": fm.LogLevel.Error,
           "guard": fm.LogLevel.Warning, "link": fm.LogLevel.Warning}


def log_level(kind: str):
    return _LEVELS.get(kind, fm.LogLevel.Info)


def _num(desc: str) -> dict:
    return {"type": "number", "description": desc}


def _vec(n: int, desc: str) -> dict:
    return {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n, "description": desc}


def _json_schema(name: str, props: dict) -> foxglove.Schema:
    body = {"title": name, "type": "object", "properties": props}
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(body).encode())


def stamp(ns: int) -> fm.Timestamp:
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def to_ns(t: float | None) -> int:
    return max(0, int(round((t or 0.0) * 1e9)))


def pose_msg(p, q_wxyz) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                   orientation=fm.Quaternion(w=float(q_wxyz[0]), x=float(q_wxyz[1]), y=float(q_wxyz[2]), z=float(q_wxyz[3])))


def grid_msg(ns: int, values_ne: np.ndarray, origin_ne, cell_ne) -> fm.Grid:
    """A float32 ``value`` grid in ``ned`` from values indexed [north, east] (rows along east)."""
    v = np.ascontiguousarray(np.asarray(values_ne, dtype=np.float32).T)
    ny, nx = v.shape
    return fm.Grid(timestamp=stamp(ns), frame_id=FRAME, pose=pose_msg((origin_ne[0], origin_ne[1], 0.0), (1.0, 0.0, 0.0, 0.0)),
                   column_count=nx, cell_size=fm.Vector2(x=float(cell_ne[0]), y=float(cell_ne[1])),
                   row_stride=4 * nx, cell_stride=4,
                   fields=[fm.PackedElementField(name="value", offset=0, type=fm.PackedElementFieldNumericType.Float32)],
                   data=v.tobytes())


def line_entity(ns: int, entity_id: str, points, rgba, thickness: float, metadata=None) -> fm.SceneUpdate:
    """One ``SceneEntity`` holding a line strip through ``points`` (N, 3) NED."""
    line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=thickness,
                            points=[fm.Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in points],
                            color=fm.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]))
    kv = [fm.KeyValuePair(key=k, value=str(v)) for k, v in (metadata or {}).items()]
    return fm.SceneUpdate(entities=[fm.SceneEntity(timestamp=stamp(ns), frame_id=FRAME, id=entity_id, lines=[line],
                                                   metadata=kv)])


class _Both:
    """One topic on the log's context and, rate-limited, on the live context (or not live)."""

    __slots__ = ("log_channel", "live_channel", "period_s", "next_s")

    def __init__(self, log_channel, live_channel, period_s: float) -> None:
        self.log_channel, self.live_channel, self.period_s, self.next_s = log_channel, live_channel, period_s, 0.0

    def log(self, msg, log_time: int) -> None:
        self.log_channel.log(msg, log_time=log_time)
        if self._live_due():
            self.live_channel.log(msg, log_time=log_time)

    def log_bytes(self, data: bytes, log_time: int) -> None:
        """``log`` of encoded bytes, past the SDK's Python type checks (a microsecond a message)."""
        self.log_channel.base.log(data, log_time)
        if self._live_due():
            self.live_channel.base.log(data, log_time)

    def _live_due(self) -> bool:
        """Whether the live view takes this message: there is one, and its period has passed."""
        if self.live_channel is None:
            return False
        if self.period_s > 0.0:
            now = time.monotonic()
            if now < self.next_s:
                return False
            self.next_s = now + self.period_s
        return True


def _proto(c: foxglove.Context, topic: str, message) -> foxglove.Channel:
    """A channel of ``tick_wire.FixedMessage`` bytes, its ``FileDescriptorSet`` declared."""
    return foxglove.Channel(topic, context=c, message_encoding="protobuf", schema=foxglove.Schema(
        name=f"companion.{message.name}", encoding="protobuf", data=message.schema_data()))


def _declare(c: foxglove.Context) -> dict:
    return {
        "tf": fc.FrameTransformsChannel("/tf", context=c),
        # PoseInFrame bytes written by tick_wire.pose_messages, under the SDK's own schema
        "pose": foxglove.Channel("/vehicle/pose", context=c, message_encoding="protobuf", schema=fm.PoseInFrame.get_schema()),
        "attitude": foxglove.Channel("/setpoint/attitude", context=c, message_encoding="protobuf",
                                     schema=fm.PoseInFrame.get_schema()),
        "setpoint": _proto(c, "/setpoint", SETPOINT),  # roll, pitch, yaw (rad), thrust, hover_thrust (0..1), u_des (m/s^2 NED)
        "error": _proto(c, "/tracking/error", TRACKING_ERROR),  # position_error (m), target_position (NED m), gamma, gamma_max
        "tick": foxglove.Channel("/companion/tick", context=c, message_encoding="protobuf", schema=foxglove.Schema(
            name=TICKS_SCHEMA_NAME, encoding="protobuf", data=ticks_descriptor())),
        "path": fc.SceneUpdateChannel("/vehicle/path", context=c),
        "waypoints": fc.SceneUpdateChannel("/planner/waypoints", context=c),
        "spline": fc.SceneUpdateChannel("/planner/spline", context=c),
        "footprint": fc.SceneUpdateChannel("/sensor/footprint", context=c),
        "map": fc.GridChannel("/map", context=c),
        "residual": fc.GridChannel("/map/residual", context=c),
        "score": foxglove.Channel("/score", context=c, message_encoding="json", schema=_json_schema(
            "companion.Score", {"score": _num("covered share of the current map's mass (SPEC 1)"),
                                "score_total": _num("sum of the per-map scores so far (eq. 1.2)"),
                                "rmse_m": _num("tracking RMSE over the survey since the first convergence"),
                                "error_m": _num("tracking error now"), "survey_time_s": _num("s of survey so far"),
                                "survey_left_s": _num("s of survey left"), "waypoints": _num("waypoints so far")})),
        "phase": foxglove.Channel("/mission/phase", context=c, message_encoding="json", schema=_json_schema(
            "companion.Phase", {"phase": {"type": "string", "description": "ground | airborne | handover | survey"},
                                "event": {"type": "string", "description": "the last phase event"}})),
        "events": fc.LogChannel("/events", context=c),
        "failsafes": fc.LogChannel("/failsafes", context=c),
    }


class FlightChannels:
    """Every channel of ``TOPICS`` on ``context`` (attributes named after the topics) and, with
    ``live_context``, the same channels there: the ones of ``RATE_LIMITED`` at most
    ``live_rate_hz`` messages a second (wall clock) each, the others all."""

    def __init__(self, context: foxglove.Context, live_context: foxglove.Context | None = None,
                 live_rate_hz: float = LIVE_RATE_HZ) -> None:
        self.context, self.live_context = context, live_context
        log = _declare(context)
        live = _declare(live_context) if live_context is not None else {}
        for name, channel in log.items():
            period = 1.0 / live_rate_hz if name in RATE_LIMITED and live_rate_hz > 0 else 0.0
            setattr(self, name, _Both(channel, live.get(name), period))

    def log_tf(self, ns: int) -> None:
        q = NED_IN_WORLD
        tf = fm.FrameTransform(timestamp=stamp(ns), parent_frame_id=WORLD, child_frame_id=FRAME,
                               translation=fm.Vector3(x=0.0, y=0.0, z=0.0),
                               rotation=fm.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3]))
        self.tf.log(fm.FrameTransforms(transforms=[tf]), log_time=ns)

    def log_footprint(self, ns: int, p, radius_m: float) -> None:
        """The sensor's footprint on the ground under ``p`` (a flat disc of ``radius_m``)."""
        disc = fm.CylinderPrimitive(pose=pose_msg((p[0], p[1], 0.0), (1.0, 0.0, 0.0, 0.0)),
                                    size=fm.Vector3(x=2 * radius_m, y=2 * radius_m, z=0.02), bottom_scale=1.0,
                                    top_scale=1.0, color=fm.Color(r=0.2, g=0.8, b=1.0, a=0.35))
        entity = fm.SceneEntity(timestamp=stamp(ns), frame_id=FRAME, id="footprint", cylinders=[disc])
        self.footprint.log(fm.SceneUpdate(entities=[entity]), log_time=ns)

    def log_event(self, ns: int, kind: str, text: str) -> None:
        log = fm.Log(timestamp=stamp(ns), level=log_level(kind), message=text, name=kind)
        self.events.log(log, log_time=ns)
        if kind == "failsafe":
            self.failsafes.log(log, log_time=ns)
