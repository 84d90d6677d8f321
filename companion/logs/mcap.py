"""MCAP flight log (``flight.mcap``) with Foxglove's own schemas, written beside FlightLog.

``McapLog`` is an observer with FlightLog's methods (``tick(**fields)``, ``event``,
``waypoint``, ``map_used``, ``save``/``close``); the mission calls both. ``tick`` only writes a
row into a preallocated chunk (as FlightLog does); a consumer thread turns rows into messages,
releasing the interpreter every ``HOLD_S`` of work so the control loop is never held up longer.
Log times are vehicle times (ns). Channels (topic: schema, when):

* ``/vehicle/pose``        foxglove.PoseInFrame, every tick (frame ``ned``: x north, y east, z down)
* ``/setpoint/attitude``   foxglove.PoseInFrame, commanded attitude at the vehicle, streaming ticks
* ``/setpoint``            JSON ``companion.Setpoint``: roll, pitch, yaw (rad), thrust, hover_thrust, u_des
* ``/tracking/error``      JSON ``companion.TrackingError``: position_error (m), target_position, gamma
* ``/companion/tick``      JSON ``companion.Tick``: every column of ``TICK_COLUMNS``, every tick
* ``/vehicle/path``        foxglove.SceneUpdate, a LinePrimitive segment of the flown path per 0.5 s
* ``/planner/waypoints``   foxglove.SceneUpdate, the waypoints so far as a line strip, per waypoint
* ``/map``                 foxglove.Grid, the uncertainty map (float32 ``value``), per map used
* ``/events``              foxglove.Log, every event (phase, link, guard, failsafe, log_error)
* ``/failsafes``           foxglove.Log, failsafe events only
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import foxglove
import numpy as np
from foxglove import channels as fc
from foxglove import messages as fm

from companion.errors import InputError
from companion.follower.attitude import quaternion_from_euler
from companion.logs.chunks import RowChunks
from companion.logs.columns import TICK_COLUMNS
from companion.logs.flightlog import jsonable, map_raster

__all__ = ["McapLog", "MCAP_NAME", "TOPICS", "PATH_PERIOD_S"]

MCAP_NAME = "flight.mcap"
FRAME = "ned"
PATH_PERIOD_S = 0.5
HOLD_S = 100e-6  # longest run of message encoding between two releases of the interpreter
TOPICS = {
    "/vehicle/pose": "foxglove.PoseInFrame",
    "/setpoint/attitude": "foxglove.PoseInFrame",
    "/setpoint": "companion.Setpoint",
    "/tracking/error": "companion.TrackingError",
    "/companion/tick": "companion.Tick",
    "/vehicle/path": "foxglove.SceneUpdate",
    "/planner/waypoints": "foxglove.SceneUpdate",
    "/map": "foxglove.Grid",
    "/events": "foxglove.Log",
    "/failsafes": "foxglove.Log",
}
_LEVELS = {"failsafe": fm.LogLevel.Error, "log_error": fm.LogLevel.Error, "guard": fm.LogLevel.Warning,
           "link": fm.LogLevel.Warning}


def _num(desc: str) -> dict:
    return {"type": "number", "description": desc}


def _vec(n: int, desc: str) -> dict:
    return {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n, "description": desc}


def _json_schema(name: str, props: dict) -> foxglove.Schema:
    body = {"title": name, "type": "object", "properties": props}
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(body).encode())


def _tick_props() -> dict:
    return {k: (_num(k) if w == 1 else _vec(w, k)) for k, w in TICK_COLUMNS.items()}


def _layout() -> list[tuple[str, int, int]]:
    """(name, first index in the row, width) of each tick column."""
    out, start = [], 0
    for name, width in TICK_COLUMNS.items():
        out.append((name, start, width))
        start += width
    return out


def _stamp(ns: int) -> fm.Timestamp:
    return fm.Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


def _pose(p, q_wxyz) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                   orientation=fm.Quaternion(w=float(q_wxyz[0]), x=float(q_wxyz[1]), y=float(q_wxyz[2]), z=float(q_wxyz[3])))


class McapLog:
    """Writes ``flight.mcap`` into ``directory`` (or to ``path``); see the module docstring."""

    def __init__(self, directory: str | Path, chunk_ticks: int = 64, path: str | Path | None = None):
        self.path = Path(path) if path is not None else Path(directory) / MCAP_NAME
        self._ctx = foxglove.Context()
        try:
            self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._ctx)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise InputError(f"{self.path}: cannot create the MCAP log ({exc})") from None
        c = self._ctx
        self._pose = fc.PoseInFrameChannel("/vehicle/pose", context=c)
        self._att = fc.PoseInFrameChannel("/setpoint/attitude", context=c)
        self._setpoint = foxglove.Channel("/setpoint", context=c, message_encoding="json", schema=_json_schema(
            "companion.Setpoint", {"roll": _num("rad"), "pitch": _num("rad"), "yaw": _num("rad"),
                                   "thrust": _num("0..1"), "hover_thrust": _num("0..1"), "u_des": _vec(3, "m/s^2 NED")}))
        self._error = foxglove.Channel("/tracking/error", context=c, message_encoding="json", schema=_json_schema(
            "companion.TrackingError", {"position_error": _num("m"), "target_position": _vec(3, "NED m"),
                                        "gamma": _num("path parameter"), "gamma_max": _num("path parameter")}))
        self._tick = foxglove.Channel("/companion/tick", context=c, message_encoding="json",
                                      schema=_json_schema("companion.Tick", _tick_props()))
        self._path = fc.SceneUpdateChannel("/vehicle/path", context=c)
        self._wps = fc.SceneUpdateChannel("/planner/waypoints", context=c)
        self._map = fc.GridChannel("/map", context=c)
        self._events = fc.LogChannel("/events", context=c)
        self._failsafes = fc.LogChannel("/failsafes", context=c)
        self._layout = _layout()
        self._path_points: list = []
        self._path_t0: float | None = None
        self._segments = 0
        self._waypoints: list = []
        self._rows = RowChunks(chunk_ticks, self._emit_rows, "mcap-writer")
        self.errors: list[str] = []
        self._behind = False
        self._closed = False
        self._last_t: float | None = None

    # -- the observer interface (control thread) -------------------------------------------
    def tick(self, **values) -> None:
        """Record one control tick (same fields as ``FlightLog.tick``)."""
        self._last_t = values.get("t", self._last_t)
        if self._rows.failure is None and not self._rows.put(values) and not self._behind:
            self._behind = True
            self.errors.append(f"{self.path}: the MCAP writer fell behind; ticks were dropped")

    def event(self, kind: str, message: str, vehicle_time_s: float | None = None, **extra) -> dict:
        """Log a phase change, failsafe or link problem (at the last tick's time when not given)."""
        t = self._last_t if vehicle_time_s is None else float(vehicle_time_s)
        self._rows.hand_over()  # the ticks before it go first
        self._rows.submit(lambda: self._emit_event(kind, message, t, extra))
        return {"kind": kind, "message": message, "t": t, **extra}

    def waypoint(self, ned, state: str, vehicle_time_s: float) -> None:
        wp = (float(ned[0]), float(ned[1]), float(ned[2]), str(state))
        self._rows.submit(lambda: self._emit_waypoint(wp, float(vehicle_time_s)))

    def map_used(self, vehicle_time_s: float, umap) -> None:
        self._rows.submit(lambda: self._emit_map(float(vehicle_time_s), umap))

    def save(self, meta: dict | None = None) -> list[str]:
        """Finish the file, ``meta`` as the MCAP metadata record ``companion`` (its JSON under
        ``json``, with ``scenario`` and ``hover_source`` beside it); returns the errors."""
        self.close(meta)
        return list(self.errors)

    def close(self, meta: dict | None = None) -> None:
        """Write what is pending and finish the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._rows.close()
        if self._rows.failure is not None:
            self.errors.append(f"{self.path}: MCAP log stopped ({self._rows.failure})")
        try:
            self._flush_path(force=True)
            if meta is not None:
                record = {"json": json.dumps(jsonable(meta))}
                record.update({k: str(meta[k]) for k in ("scenario", "hover_source") if meta.get(k) is not None})
                self._writer.write_metadata("companion", record)
            self._writer.close()
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            self.errors.append(f"{self.path}: MCAP log not finished ({exc})")

    # -- the consumer thread ---------------------------------------------------------------
    def _emit_rows(self, rows: np.ndarray) -> None:
        layout = self._layout
        clock = time.perf_counter
        last_yield = clock()
        for row in rows.tolist():
            values = {k: (row[a] if w == 1 else row[a : a + w]) for k, a, w in layout}
            t = values["t"]
            ns = _ns(t)
            stamp = _stamp(ns)
            p = values["position"]
            self._pose.log(fm.PoseInFrame(timestamp=stamp, frame_id=FRAME, pose=_pose(p, values["q"])), log_time=ns)
            self._tick.log(values, log_time=ns)
            if values["streaming"] > 0.5:
                roll, pitch, yaw = values["rpy"]
                q = quaternion_from_euler(roll, pitch, yaw)
                self._att.log(fm.PoseInFrame(timestamp=stamp, frame_id=FRAME, pose=_pose(p, q)), log_time=ns)
                self._setpoint.log({"roll": roll, "pitch": pitch, "yaw": yaw, "thrust": values["thrust"],
                                    "hover_thrust": values["hover_thrust"], "u_des": values["u_des"]}, log_time=ns)
                self._error.log({"position_error": values["position_error"], "target_position": values["target_position"],
                                 "gamma": values["gamma"], "gamma_max": values["gamma_max"]}, log_time=ns)
            if self._path_t0 is None:
                self._path_t0 = t
            self._path_points.append((t, values["position"]))
            if t - self._path_t0 >= PATH_PERIOD_S:
                self._flush_path()
            if clock() - last_yield >= HOLD_S:
                time.sleep(0)  # release the interpreter: the control thread waits at most ~HOLD_S
                last_yield = clock()

    def _flush_path(self, force: bool = False) -> None:
        pts = self._path_points
        if len(pts) < 2 and not (force and pts):
            return
        t = pts[-1][0]
        ns = _ns(t)
        line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=0.05,
                                points=[fm.Point3(x=p[0], y=p[1], z=p[2]) for _, p in pts],
                                color=fm.Color(r=1.0, g=0.2, b=0.2, a=1.0))
        entity = fm.SceneEntity(timestamp=_stamp(ns), frame_id=FRAME, id=f"path-{self._segments}", lines=[line])
        self._path.log(fm.SceneUpdate(entities=[entity]), log_time=ns)
        self._segments += 1
        self._path_points = [pts[-1]]  # the next segment starts where this one ends
        self._path_t0 = t

    def _emit_event(self, kind: str, message: str, t: float | None, extra: dict) -> None:
        ns = _ns(t or 0.0)
        text = message if not extra else f"{message} {json.dumps(extra, default=str)}"
        log = fm.Log(timestamp=_stamp(ns), level=_LEVELS.get(kind, fm.LogLevel.Info), message=text, name=kind)
        self._events.log(log, log_time=ns)
        if kind == "failsafe":
            self._failsafes.log(log, log_time=ns)

    def _emit_waypoint(self, wp, t: float) -> None:
        self._waypoints.append(wp)
        ns = _ns(t)
        line = fm.LinePrimitive(type=fm.LinePrimitiveLineType.LineStrip, thickness=0.03,
                                points=[fm.Point3(x=w[0], y=w[1], z=w[2]) for w in self._waypoints],
                                color=fm.Color(r=1.0, g=1.0, b=1.0, a=1.0))
        entity = fm.SceneEntity(timestamp=_stamp(ns), frame_id=FRAME, id="waypoints", lines=[line],
                                metadata=[fm.KeyValuePair(key="state", value=wp[3])])
        self._wps.log(fm.SceneUpdate(entities=[entity]), log_time=ns)

    def _emit_map(self, t: float, umap) -> None:
        grid = map_raster(umap)
        v = np.ascontiguousarray(np.asarray(grid.values, dtype=np.float32).T)  # rows along east (y)
        ny, nx = v.shape
        b = grid.bounds
        ns = _ns(t)
        msg = fm.Grid(timestamp=_stamp(ns), frame_id=FRAME, pose=_pose((b[0], b[2], 0.0), (1.0, 0.0, 0.0, 0.0)),
                      column_count=nx, cell_size=fm.Vector2(x=grid.resolution, y=grid.resolution),
                      row_stride=4 * nx, cell_stride=4,
                      fields=[fm.PackedElementField(name="value", offset=0, type=fm.PackedElementFieldNumericType.Float32)],
                      data=v.tobytes())
        self._map.log(msg, log_time=ns)
