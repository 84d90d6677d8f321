"""The control tick: one setpoint per pose, then the declared observers (SPEC §9).

``ControlTick.run()`` is the pose -> setpoint path: for each pose the follower computes the
command, the setpoint is sent, the envelope is checked, and only then the observers run
(logging, waypoint feed, planner/estimator feed, coverage score). Nothing here waits: the
planner and the map source live in the survey's worker thread, and observers must be cheap.

The hand-over (issue 11 item 2): ``hold(q, thrust)`` sends the autopilot's own last command
instead of the follower's until ``release(blend_s)`` (external control accepted); then the
follower restarts and blends from that command to its own (``Follower.begin_handover``, inside
the follower so its estimators see the thrust actually sent).
"""

from __future__ import annotations

import asyncio
import copy
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from companion.follower import Follower, FollowerCommand
from companion.mavlink_io.errors import LinkError
from companion.mavlink_io.streams import PoseStreams
from companion.mavlink_io.setpoint import SetpointError
from companion.mission.envelope import Breach, Envelope
from companion.mission.heap import HeapFreeze

__all__ = ["ControlTick", "TickObserver", "TickRecord"]

_LEVEL = (1.0, 0.0, 0.0, 0.0)
#: GIL switch interval while the control loop runs (s): how long a pose may wait for a thread.
GIL_SWITCH_S = 0.0005
#: time step of the second dry tick of ``ControlTick.warm_up`` (s; a pose period at 50 Hz)
WARM_PERIOD_S = 0.02


@dataclass(slots=True)
class TickRecord:
    """One tick as the observers see it (``command`` is None when not streaming)."""

    pose: Any  # mavlink_io.Pose
    command: FollowerCommand | None
    thrust_sent: float
    tick_us: float
    latency_us: float
    sent_wall_s: float
    surveying: bool
    airborne: bool


class TickObserver(Protocol):
    """Something that looks at every tick after the setpoint is out; must not block."""

    def on_tick(self, tick: TickRecord) -> None: ...


class ControlTick:
    """The pose -> setpoint path of the mission (see module docstring).

    ``follower`` is set by the mission once the hover thrust is known; ``streaming`` makes
    poses answered with setpoints; ``envelope`` (set at the hand-over) is checked each
    streamed tick, its path limits armed once the hand-over is done and the follower has
    converged, and ``on_breach(breach)`` called once; ``say_event(kind, message)`` records
    events. ``observers`` is the declared list of ``TickObserver``.
    """

    def __init__(self, vehicle, *, converged_m: float,
                 on_breach: Callable[[Breach], None],
                 say_event: Callable[[str, str], None]) -> None:
        self.vehicle = vehicle
        self.follower: Follower | None = None
        self.held: tuple[tuple[float, float, float, float], float] | None = None
        self.envelope: Envelope | None = None
        self.converged_m = float(converged_m)
        self.observers: list[TickObserver] = []
        self.streaming = False
        self.surveying = False
        self.error: BaseException | None = None
        self.heap = HeapFreeze()   # start-up's objects out of the collector's scans while streaming
        self._on_breach = on_breach
        self._say_event = say_event
        self._prev_t: float | None = None
        self._breached = False

    def start_streaming(self, warm_pose=None) -> None:
        """Answer poses from now on; with ``warm_pose`` (the vehicle's current pose) first
        ``warm_up`` on it, so the first answered pose costs what the later ones do. The objects
        alive now are frozen out of the collector's scans until ``stop_streaming``
        (``mission.heap``: a full collection of them is ~16 ms of CPU here)."""
        self.heap.freeze()
        if warm_pose is not None:
            self.warm_up(warm_pose)
        self._prev_t = None
        self.streaming = True

    def warm_up(self, pose, period_s: float = WARM_PERIOD_S) -> None:
        """Dry ticks on ``pose`` whose output is discarded: a copy of the follower ticks once
        with no time step (as the first answered pose does) and once ``period_s`` later, so its
        first-call costs (numpy's first calls, caches and buffers made on first use) are paid
        before the stream starts; the follower itself is untouched. (A ``gc.collect()`` here
        was measured to make the first tick slower, 3.2x the later ones instead of 1.4x.)"""
        if self.follower is None:
            return
        dry = copy.deepcopy(self.follower)
        for dt in (0.0, period_s):
            dry.tick(dt, pose.position_ned, pose.velocity_ned)

    def stop_streaming(self) -> None:
        self.streaming = False
        self.heap.thaw()

    def hold(self, q_wxyz, thrust: float) -> None:
        """Send ``(q_wxyz, thrust)`` (the autopilot's own command) instead of the follower's
        until ``release``: the autopilot does not follow our setpoints yet."""
        self.held = (tuple(float(c) for c in q_wxyz), float(thrust))

    def release(self, blend_s: float) -> None:
        """External control is accepted: the follower restarts (what it computed while its
        commands were not flown is dropped) and blends from the held command to its own over
        ``blend_s`` vehicle seconds."""
        held, self.held = self.held, None
        f = self.follower
        if held is not None and f is not None:
            f.reset()
            f.begin_handover(held[1], held[0], blend_s)

    @property
    def handover_done(self) -> bool:
        """True once the follower's own command is sent unblended (nothing held)."""
        f = self.follower
        return self.held is None and (f is None or not f.handover_active)

    def on_pose(self, pose) -> None:
        """Answer one pose (synchronous and cheap)."""
        v = self.vehicle
        follower = self.follower
        if not self.streaming or follower is None:
            self._prev_t = None
            rec = TickRecord(pose, None, 0.0, 0.0, 0.0, 0.0, False,
                             v.armed and v.landed_state != "ON_GROUND")
            for obs in self.observers:
                obs.on_tick(rec)
            return
        t0 = time.perf_counter_ns()
        t = pose.time_s
        dt = 0.0 if self._prev_t is None else t - self._prev_t
        self._prev_t = t
        if dt < 0.0:  # the vehicle's clock went back (a new time base): restart dt
            self._say_event("link", f"vehicle time went back {-dt:.3f} s; control time step restarted")
            dt = 0.0
        p = pose.position_ned
        cmd = follower.tick(dt, p, pose.velocity_ned)
        q, thrust = cmd.quaternion, cmd.thrust
        if self.held is not None:
            q, thrust = self.held
        try:
            v.send_attitude_target(q, thrust, t)
        except SetpointError as exc:  # the guard refused: hover level instead
            self._say_event("guard", f"setpoint refused: {exc}")
            thrust = follower.hover_thrust
            v.send_attitude_target(_LEVEL, thrust, t)
        sent_wall = time.monotonic()
        t1 = time.perf_counter_ns()
        latency_us = (sent_wall - pose.received_monotonic_s) * 1e6
        env = self.envelope
        if env is not None and not self._breached:
            if not env.path_armed and self.handover_done and cmd.position_error <= self.converged_m:
                env.arm()
            breach = env.check(p, cmd.target_position)
            if breach is not None:
                self._breached = True
                self._on_breach(breach)
        rec = TickRecord(pose, cmd, thrust, (t1 - t0) / 1000.0, latency_us, sent_wall,
                         self.surveying, True)
        for obs in self.observers:
            obs.on_tick(rec)

    async def run(self) -> None:
        """Tick on every pose until the vehicle closes; a bug stops streaming, never raises.

        A ``PoseStreams`` vehicle with ``ticks_in_read`` (the pymavlink backend) calls the tick
        synchronously as its read of the pose ends (``add_pose_listener``: no task switch
        between pose and setpoint); any other vehicle is read through ``poses()``."""
        # The planner's worker thread holds the GIL while it computes (milliseconds): with
        # Python's default 5 ms switch interval a pose could wait that long for the tick.
        switch = sys.getswitchinterval()
        sys.setswitchinterval(min(switch, GIL_SWITCH_S))
        try:
            await self._run()
        finally:
            sys.setswitchinterval(switch)

    async def _run(self) -> None:
        if isinstance(self.vehicle, PoseStreams) and self.vehicle.ticks_in_read:
            await self._run_listening(self.vehicle)
            return
        try:
            async for pose in self.vehicle.poses():
                self.on_pose(pose)
        except LinkError:
            return  # the vehicle was closed
        except Exception as exc:  # noqa: BLE001 - a bug must not leave the vehicle unattended
            self._stopped_by(exc)

    def _stopped_by(self, exc: BaseException) -> None:
        self.error = exc
        self.streaming = False
        self.heap.thaw()
        self._say_event("error", f"control loop stopped: {exc!r}")

    async def _run_listening(self, vehicle: PoseStreams) -> None:
        stop = asyncio.Event()

        def listener(pose) -> None:
            if stop.is_set():
                return
            try:
                self.on_pose(pose)
            except LinkError:
                stop.set()  # the vehicle was closed
            except Exception as exc:  # noqa: BLE001 - must not leave the vehicle unattended
                self._stopped_by(exc)
                stop.set()

        vehicle.add_pose_listener(listener)
        waits = [asyncio.ensure_future(stop.wait()), asyncio.ensure_future(vehicle.wait_closed())]
        try:
            await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
        finally:
            vehicle.remove_pose_listener(listener)
            for w in waits:
                w.cancel()
