"""MCAP flight log (``flight.mcap``) and the live view's feed, with Foxglove's own schemas.

``McapLog`` is an observer with FlightLog's methods (``tick(**fields)``, ``event``,
``waypoint``, ``map_used``, ``save``/``close``); the mission calls both. ``tick`` only writes a
row into a preallocated chunk (as FlightLog does); a consumer thread turns rows into messages on
the channels of ``companion.logs.channels`` (the per-tick messages written a chunk at a time by numpy,
``companion.logs.tick_wire``; the writer's CPU per tick cut 3x, README "Never late"): ``context`` feeds the ``flight.mcap`` writer; with
``live`` the same channels are declared on ``live_context`` too (the WebSocket server's, ``companion
run --live``), the per-tick ones at most ``live_rate_hz`` each, everything else as logged; releasing the interpreter every ``HOLD_S`` of work so the control loop is never held up longer.
With ``flush_period_s`` (live) the rows are also handed over every that many wall seconds, so
the view lags the flight by at most about that. Log times are vehicle times (ns). Channels
(topic: schema, when):

* ``/tf``                  foxglove.FrameTransforms, ``world`` -> ``ned``, every ``TF_PERIOD_S``
* ``/vehicle/pose``        foxglove.PoseInFrame, every tick (frame ``ned``: x north, y east, z down)
* ``/setpoint/attitude``   foxglove.PoseInFrame, commanded attitude at the vehicle, streaming ticks
* ``/setpoint``            protobuf ``companion.Setpoint``: roll, pitch, yaw (rad), thrust, hover_thrust, u_des
* ``/tracking/error``      protobuf ``companion.TrackingError``: position_error (m), target_position, gamma, gamma_max
* ``/companion/tick``      protobuf ``companion.Ticks``: every column of ``TICK_COLUMNS`` for every tick, one
                           message per chunk of rows (``chunk_ticks``, or fewer at a hand-over), stamped
                           with its last tick's time (``tick_wire``; ``mcap_read`` reads it back)
* ``/vehicle/path``        foxglove.SceneUpdate, a LinePrimitive segment of the flown path per 0.5 s
* ``/planner/waypoints``   foxglove.SceneUpdate, the waypoints as line strips of at most 65 points, per waypoint (``waypoint_strip``)
* ``/planner/spline``      foxglove.SceneUpdate, the B-spline through them (the follower's path; its last ``SPLINE_SEGMENTS``), per waypoint
* ``/sensor/footprint``    foxglove.SceneUpdate, the footprint disc under the vehicle, per ``FOOTPRINT_PERIOD_S``
* ``/map``                 foxglove.Grid, the uncertainty map (float32 ``value``), per map used
* ``/map/residual``        foxglove.Grid, ``h (1 - c)`` of what was surveyed, per ``RESIDUAL_PERIOD_S`` of survey
* ``/score``               JSON ``companion.Score``: score, RMSE so far, error now, survey time, per ``SCORE_PERIOD_S``
* ``/mission/phase``       JSON ``companion.Phase``: the phase the ticks show, at each change and phase event
* ``/events``              foxglove.Log, every event (phase, link, guard, failsafe, log_error)
* ``/failsafes``           foxglove.Log, failsafe events only
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from companion.errors import InputError
from companion.follower.bspline import BASIS_MATRIX, StreamingBSpline
from companion.logs.channels import LIVE_RATE_HZ, TOPICS, FlightChannels, grid_msg, line_entity, to_ns
from companion.logs.chunks import RowChunks
from companion.logs.columns import TICK_COLUMNS
from companion.logs.tick_wire import SETPOINT, TRACKING_ERROR, encode_ticks, pose_messages, quaternions_from_euler
from companion.logs.flightlog import jsonable, map_raster
from companion.logs.live_state import FlightTracker, LiveState, tick_phase
from companion.logs.waypoint_strip import WaypointStrip

__all__ = ["McapLog", "MCAP_NAME", "TOPICS", "PATH_PERIOD_S", "FOOTPRINT_PERIOD_S", "SCORE_PERIOD_S",
           "RESIDUAL_PERIOD_S", "TF_PERIOD_S"]

MCAP_NAME = "flight.mcap"
PATH_PERIOD_S = 0.5
FOOTPRINT_PERIOD_S = 0.2
SCORE_PERIOD_S = 0.5
RESIDUAL_PERIOD_S = 2.0
TF_PERIOD_S = 1.0
LATCHED = ("/map", "/map/residual", "/planner/waypoints", "/planner/spline")
SPLINE_SAMPLES = 8  # points per B-spline segment drawn
SPLINE_SEGMENTS = 64  # the last segments drawn (the plan near the vehicle; bounded work per waypoint)
COMPRESSIONS = {"default": None, "zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}
HOLD_S = 100e-6  # longest run of message encoding between two releases of the interpreter


def _layout() -> list[tuple[str, int, int]]:
    """(name, first index in the row, width) of each tick column."""
    out, start = [], 0
    for name, width in TICK_COLUMNS.items():
        out.append((name, start, width))
        start += width
    return out


class _Every:
    """True once per ``period`` of the times it is given (the first time included)."""

    def __init__(self, period: float) -> None:
        self.period, self.next = period, None

    def __call__(self, t: float) -> bool:
        if self.next is None or t >= self.next:
            self.next = t + self.period
            return True
        return False

    def rows(self, times: np.ndarray) -> list[int]:
        """The indices of ``times`` at which ``__call__`` would be True, in turn (found by
        bisection when ``times`` never decrease, else tick by tick)."""
        if len(times) > 1 and bool((np.diff(times) < 0.0).any()):  # the vehicle's clock went back
            return [k for k, t in enumerate(times.tolist()) if self(t)]
        out: list[int] = []
        i, n = 0, len(times)
        while i < n:
            j = i if self.next is None else i + int(np.searchsorted(times[i:], self.next, side="left"))
            if j >= n:
                break
            out.append(j)
            self.next = float(times[j]) + self.period
            i = j + 1
        return out


class McapLog:
    """Writes ``flight.mcap`` into ``directory`` (or to ``path``; nothing with ``write_file=False``:
    channels only, for the live view); see the module docstring. ``sensor_radius_m`` (the disc the
    score counts, as ``Survey``'s) and ``duration_s`` (planned survey) feed the score, residual and
    status."""

    def __init__(self, directory: str | Path, chunk_ticks: int = 64, path: str | Path | None = None, *,
                 write_file: bool = True, sensor_radius_m: float = 1.0, duration_s: float | None = None,
                 flush_period_s: float | None = None, live: bool = False, live_rate_hz: float = LIVE_RATE_HZ,
                 compression: str = "default"):
        self.path = Path(path) if path is not None else Path(directory) / MCAP_NAME
        self.context = foxglove.Context()
        self._writer = None
        if write_file:
            try:
                self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self.context,
                                                  writer_options=write_options(compression))
            except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
                raise InputError(f"{self.path}: cannot create the MCAP log ({exc})") from None
        self.live_context = foxglove.Context() if live else None  # the live server's
        self.ch = FlightChannels(self.context, self.live_context, live_rate_hz)
        self.tracker = FlightTracker(sensor_radius_m, duration_s)
        self._radius = float(sensor_radius_m)
        self._layout = _layout()
        self._cols = {k: (a if w == 1 else slice(a, a + w)) for k, a, w in self._layout}
        self._path_points: list = []
        self._path_t0: float | None = None
        self._segments = 0
        self._strip = WaypointStrip()
        self._spline = StreamingBSpline()
        self._every = {k: _Every(v) for k, v in (("tf", TF_PERIOD_S), ("footprint", FOOTPRINT_PERIOD_S),
                                                  ("score", SCORE_PERIOD_S), ("residual", RESIDUAL_PERIOD_S))}
        self._phase = None
        self._phase_event = ""
        self._latched: dict[str, tuple] = {}  # topic -> (channel, message): the last of each LATCHED
        self._rows = RowChunks(chunk_ticks, self._emit_rows, "mcap-writer")
        self.errors: list[str] = []
        self._behind = False
        self._closed = False
        self._last_t: float | None = None
        self._flush_period = flush_period_s
        self._next_flush = 0.0

    def repeat_latched(self, topic: str | None = None) -> None:
        """Send the live view again the last message of the channels that change rarely (map,
        residual, waypoints, spline), or of ``topic`` only: a viewer that subscribes late sees them.
        Thread-safe (the live server's listener calls it); the consumer thread does the work."""
        if self.live_context is not None and (topic is None or topic in LATCHED):
            self._rows.submit(lambda: self._emit_latched(topic))

    def state(self) -> LiveState:
        """The flight so far as the consumer thread last saw it (any thread may call it)."""
        return self.tracker.snapshot()

    # -- the observer interface (control thread) -------------------------------------------
    def tick(self, **values) -> None:
        """Record one control tick (same fields as ``FlightLog.tick``)."""
        self._last_t = values.get("t", self._last_t)
        self._after_put(self._rows.failure is not None or self._rows.put(values))

    def tick_row(self, row) -> None:
        """Record one control tick given as a whole row (as ``FlightLog.tick_row``)."""
        self._last_t = row[0]
        self._after_put(self._rows.failure is not None or self._rows.put_row(row))

    def _after_put(self, kept: bool) -> None:
        """Note a dropped row once, and hand the rows over every flush period (live)."""
        if not kept and not self._behind:
            self._behind = True
            self.errors.append(f"{self.path}: the MCAP writer fell behind; ticks were dropped")
        if self._flush_period is not None:
            now = time.monotonic()
            if now >= self._next_flush:
                self._next_flush = now + self._flush_period
                self._rows.hand_over()

    def event(self, kind: str, message: str, vehicle_time_s: float | None = None, **extra) -> dict:
        """Log a phase change, failsafe or link problem (at the last tick's time when not given)."""
        t = self._last_t if vehicle_time_s is None else float(vehicle_time_s)
        self._rows.hand_over()  # the ticks before it go first
        self._rows.submit(lambda: self._emit_event(kind, message, t, extra))
        return {"kind": kind, "message": message, "t": t, **extra}

    def waypoint(self, ned, state: str, vehicle_time_s: float) -> None:
        wp = (float(ned[0]), float(ned[1]), float(ned[2]), str(state))
        self._rows.hand_over()
        self._rows.submit(lambda: self._emit_waypoint(wp, float(vehicle_time_s)))

    def map_used(self, vehicle_time_s: float, umap) -> None:
        self._rows.hand_over()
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
            final = self.tracker.snapshot()
            if final.t is not None and final.survey_time_s > 0:  # the flight's last word: score and residual
                self._emit_score(final, to_ns(final.t))
                self._emit_residual(final.t)
            if self._writer is not None:
                if meta is not None:
                    record = {"json": json.dumps(jsonable(meta))}
                    record.update({k: str(meta[k]) for k in ("scenario", "hover_source") if meta.get(k) is not None})
                    self._writer.write_metadata("companion", record)
                self._writer.close()
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            self.errors.append(f"{self.path}: MCAP log not finished ({exc})")

    # -- the consumer thread ---------------------------------------------------------------
    def _emit_rows(self, rows: np.ndarray) -> None:
        if self._writer is None and self.live_context is None:  # nobody reads the messages: the state only
            self._track(rows)
            return
        ch = self.ch
        clock = time.perf_counter
        last_yield = clock()
        c = self._cols
        ns = np.maximum(np.round(rows[:, 0] * 1e9), 0.0).astype(np.int64).tolist()
        p = rows[:, c["position"]]
        on = rows[:, c["streaming"]] > 0.5
        ons = np.flatnonzero(on)
        sub = rows[ons]
        # numpy writes a chunk's messages at once: the poses, then the commanded attitudes
        both = pose_messages(ns + [ns[i] for i in ons], np.vstack([p, p[ons]]),
                             np.vstack([rows[:, c["q"]], quaternions_from_euler(sub[:, c["rpy"]])]))
        poses, att = both[: len(ns)], iter(both[len(ns) :])
        cols = {k: sub[:, c[k]] for k in ("thrust", "hover_thrust", "u_des", "position_error", "target_position",
                                          "gamma", "gamma_max")}
        cols.update(roll=sub[:, c["rpy"]][:, 0], pitch=sub[:, c["rpy"]][:, 1], yaw=sub[:, c["rpy"]][:, 2])
        setpoints, errors = iter(SETPOINT.encode(cols)), iter(TRACKING_ERROR.encode(cols))
        on = on.tolist()
        for k, msg in enumerate(poses):  # the per-tick messages, in time order
            n = ns[k]
            ch.pose.log_bytes(msg, n)
            if on[k]:
                ch.attitude.log_bytes(next(att), n)
                ch.setpoint.log_bytes(next(setpoints), n)
                ch.error.log_bytes(next(errors), n)
            if clock() - last_yield >= HOLD_S:
                time.sleep(0)  # release the interpreter: the control thread waits at most ~HOLD_S
                last_yield = clock()
        self._emit_sparse(rows, ns)
        ch.tick.log_bytes(encode_ticks(rows), ns[-1])  # the chunk's rows, stamped with its last tick
        self._track(rows)

    def _emit_sparse(self, rows: np.ndarray, ns: list[int]) -> None:
        """What a chunk's ticks publish now and then: /tf, footprints, path segments, phases."""
        ch, c = self.ch, self._cols
        times = rows[:, 0]
        for k in self._every["tf"].rows(times):
            ch.log_tf(ns[k])
        air = np.flatnonzero(rows[:, c["airborne"]] > 0.5)
        for k in air[self._every["footprint"].rows(times[air])].tolist():
            ch.log_footprint(ns[k], rows[k, c["position"]].tolist(), self._radius)
        flags = rows[:, [c["airborne"], c["streaming"], c["surveying"]]]
        changed = np.flatnonzero(np.r_[True, (flags[1:] != flags[:-1]).any(axis=1)])
        for k in changed.tolist():
            phase = tick_phase(*flags[k].tolist())
            if phase != self._phase:
                self._phase = phase
                ch.phase.log({"phase": phase, "event": self._phase_event}, log_time=ns[k])
        if self._path_t0 is None:
            self._path_t0 = float(times[0])
        tl, pl = times.tolist(), rows[:, c["position"]].tolist()
        if len(tl) > 1 and bool((np.diff(times) < 0.0).any()):  # the vehicle's clock went back: tick by tick
            for t, pk in zip(tl, pl):
                self._path_points.append((t, pk))
                if t - self._path_t0 >= PATH_PERIOD_S:
                    self._flush_path()
            return
        i = 0
        while i < len(tl):  # the path: a segment each PATH_PERIOD_S of ticks
            j = i + int(np.searchsorted(times[i:], self._path_t0 + PATH_PERIOD_S, side="left"))
            self._path_points.extend(zip(tl[i : j + 1], pl[i : j + 1]))
            if j < len(tl):
                self._flush_path()
            i = j + 1

    def _track(self, rows: np.ndarray) -> None:
        """The flight so far (score, RMSE, residual) from a chunk of rows, and its messages."""
        col = {k: rows[:, a] if w == 1 else rows[:, a : a + w] for k, a, w in self._layout}
        self.tracker.rows(col["t"], col["position"], col["airborne"], col["streaming"], col["surveying"],
                          col["position_error"])
        s = self.tracker.snapshot()
        if s.t is None:
            return
        ns = to_ns(s.t)
        if s.phase == "survey" and self._every["score"](s.t):
            self._emit_score(s, ns)
        if s.phase == "survey" and self._every["residual"](s.t):
            self._emit_residual(s.t)

    def _emit_score(self, s: LiveState, ns: int) -> None:
        self.ch.score.log(_known(score=s.score, score_total=s.score_total, rmse_m=s.rmse_m, error_m=s.error_m,
                                 survey_time_s=s.survey_time_s, survey_left_s=s.survey_left_s,
                                 waypoints=s.waypoints), log_time=ns)

    def _emit_residual(self, t: float | None) -> None:
        res = self.tracker.residual()
        if res is not None and t is not None:
            self._log_latched("/map/residual", self.ch.residual, grid_msg(to_ns(t), *res), to_ns(t))

    def _flush_path(self, force: bool = False) -> None:
        pts = self._path_points
        if len(pts) < 2 and not (force and pts):
            return
        t = pts[-1][0]
        ns = to_ns(t)
        self.ch.path.log(line_entity(ns, f"path-{self._segments}", [p for _, p in pts], (1.0, 0.2, 0.2, 1.0), 0.05),
                         log_time=ns)
        self._segments += 1
        self._path_points = [pts[-1]]  # the next segment starts where this one ends
        self._path_t0 = t

    def _emit_event(self, kind: str, message: str, t: float | None, extra: dict) -> None:
        ns = to_ns(t)
        self.ch.log_event(ns, kind, message if not extra else f"{message} {json.dumps(extra, default=str)}")
        self.tracker.event(kind, message)
        if kind == "phase":
            self._phase_event = message
            self.ch.phase.log({"phase": self._phase or "ground", "event": message}, log_time=ns)

    def _emit_waypoint(self, wp, t: float) -> None:
        self.tracker.waypoint()
        ns = to_ns(t)
        self._log_latched("/planner/waypoints", self.ch.waypoints, self._strip.add(wp, ns), ns)
        self._spline.append(wp[:3])
        pts = spline_points(self._spline.control_points, SPLINE_SAMPLES, SPLINE_SEGMENTS)
        if len(pts):
            self._log_latched("/planner/spline", self.ch.spline, line_entity(ns, "spline", pts, (0.3, 1.0, 0.3, 1.0), 0.04), ns)

    def _emit_map(self, t: float, umap) -> None:
        grid = map_raster(umap)
        b = grid.bounds
        ns = to_ns(t)
        self._log_latched("/map", self.ch.map, grid_msg(ns, grid.values, (b[0], b[2]), (grid.resolution, grid.resolution)), ns)
        self.tracker.new_map(umap)

    def _log_latched(self, topic: str, channel, msg, ns: int) -> None:
        self._latched[topic] = (channel, msg, ns)
        channel.log(msg, log_time=ns)

    def _emit_latched(self, topic: str | None) -> None:
        """To the live view only (the log has them already)."""
        for name, (channel, msg, ns) in list(self._latched.items()):
            if (topic is None or name == topic) and channel.live_channel is not None:
                for m, t in (self._strip.closed if name == "/planner/waypoints" else ()):
                    channel.live_channel.log(m, log_time=t)  # the full chunks, then the current one
                channel.live_channel.log(msg, log_time=ns)


def write_options(compression: str) -> MCAPWriteOptions:
    """The MCAP writer's options: chunk ``compression`` one of ``COMPRESSIONS``."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
    if compression == "default":
        return MCAPWriteOptions()
    return MCAPWriteOptions(compression=COMPRESSIONS[compression])


def spline_points(control: np.ndarray, samples: int, segments: int) -> np.ndarray:
    """Eq. 3.12: the uniform cubic B-spline of ``control`` (N, 3) over its last ``segments``
    complete segments, ``samples`` points each (and the end), vectorized; (M, 3)."""
    n = len(control) - 3
    if n < 1:
        return np.zeros((0, 3))
    first = max(0, n - segments)
    t = np.linspace(0.0, 1.0, samples, endpoint=False)
    T = np.stack([t**3, t**2, t, np.ones_like(t)], axis=1) @ BASIS_MATRIX / 6.0  # (samples, 4)
    idx = np.arange(first, n)[:, None] + np.arange(4)[None, :]  # (segments, 4)
    pts = np.einsum("sk,gkd->gsd", T, control[idx]).reshape(-1, 3)
    end = (np.array([1.0, 1.0, 1.0, 1.0]) @ BASIS_MATRIX / 6.0) @ control[n - 1 : n + 3]
    return np.vstack([pts, end])


def _known(**values) -> dict:
    """The values that are known (JSON has no NaN: an unknown one is left out)."""
    return {k: float(v) for k, v in values.items() if v is not None}
