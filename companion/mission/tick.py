"""The control tick: one setpoint per pose, then the declared observers (SPEC §9).

``ControlTick.run()`` is the pose -> setpoint path: for each pose the follower computes the
command, the hand-over blend mixes in the autopilot's own last command, the envelope is
checked, the setpoint is sent, and only then the observers run (logging, waypoint feed,
planner/estimator feed, coverage score). Nothing here waits: the planner and the map source
live in the survey's worker thread, and observers must be cheap.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol

from companion.follower import Follower, FollowerCommand
from companion.mavlink_io.errors import LinkError
from companion.mavlink_io.setpoint import SetpointError
from companion.mission.blend import HandoverBlend
from companion.mission.envelope import Breach, Envelope

__all__ = ["ControlTick", "TickObserver", "TickRecord"]

_LEVEL = (1.0, 0.0, 0.0, 0.0)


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
    streamed tick and ``on_breach(breach)`` called once; ``say_event(kind, message)`` records
    events. ``observers`` is the declared list of ``TickObserver``.
    """

    def __init__(self, vehicle, *, blend: HandoverBlend, converged_m: float,
                 on_breach: Callable[[Breach], None],
                 say_event: Callable[[str, str], None]) -> None:
        self.vehicle = vehicle
        self.follower: Follower | None = None
        self.blend = blend
        self.envelope: Envelope | None = None
        self.converged_m = float(converged_m)
        self.observers: list[TickObserver] = []
        self.streaming = False
        self.surveying = False
        self.error: BaseException | None = None
        self._on_breach = on_breach
        self._say_event = say_event
        self._prev_t: float | None = None
        self._breached = False

    def start_streaming(self) -> None:
        self._prev_t = None
        self.streaming = True

    def stop_streaming(self) -> None:
        self.streaming = False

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
        q, thrust = self.blend.apply(t, cmd.quaternion, cmd.thrust)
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
            if not env.path_armed and self.blend.done and cmd.position_error <= self.converged_m:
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
        """Tick on every pose until the vehicle closes; a bug stops streaming, never raises."""
        try:
            async for pose in self.vehicle.poses():
                self.on_pose(pose)
        except LinkError:
            return  # the vehicle was closed
        except Exception as exc:  # noqa: BLE001 - a bug must not leave the vehicle unattended
            self.error = exc
            self.streaming = False
            self._say_event("error", f"control loop stopped: {exc!r}")
