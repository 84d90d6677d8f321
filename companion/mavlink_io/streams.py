"""What both backends share: pose fan-out to async streams, state waits, link-health ages,
the signing key named by the link config.

A class using ``PoseStreams`` sets ``self._subs = []``, ``self._state_changed =
asyncio.Event()``, ``self._closed``, ``self.pose``, ``self.last_heartbeat_monotonic`` and
``self.dropped`` (a Counter), ``self.transport``, ``self._assembler``, ``self.flavour`` (an
``AutopilotFlavour``) and ``self.attitude_targets`` (a deque of ``_TARGET_HISTORY``), calls
``_publish(pose)`` for each accepted pose, ``_record_attitude_target`` for each
ATTITUDE_TARGET, and sets ``_state_changed`` when armed / mode / landed state change.
"""

from __future__ import annotations

import asyncio
import collections
import math
import time
from typing import Any, AsyncIterator, Callable, NamedTuple

from companion.mavlink_io.errors import LinkError
from companion.mavlink_io.pose import Pose
from companion.mavlink_io.setpoint import SetpointLimits
from companion.mavlink_io.signing import SigningConfig, load_key_env, load_key_file

__all__ = ["PoseStreams", "AttitudeTarget", "signing_from_config"]

_TARGET_HISTORY = 64  # ATTITUDE_TARGETs kept: several seconds at PX4's 10 Hz or more


def signing_from_config(config: Any) -> SigningConfig | None:
    """The SigningConfig described by ``config`` (key file or env variable), or None."""
    if config.signing_key_file:
        key = load_key_file(config.signing_key_file)
    elif config.signing_key_env:
        key = load_key_env(config.signing_key_env)
    else:
        return None
    return SigningConfig(key=key, link_id=config.signing_link_id)


class AttitudeTarget(NamedTuple):
    """What the autopilot's own controller commands (ATTITUDE_TARGET), vehicle time."""

    time_s: float
    q_wxyz: tuple[float, float, float, float]
    thrust: float


class _PoseSubscription:
    def __init__(self, maxlen: int) -> None:
        self.items: collections.deque[Pose] = collections.deque(maxlen=maxlen)
        self.event = asyncio.Event()


class PoseStreams:
    """Mixin: ``poses()``, ``add_pose_listener()``, ``next_pose()``, ``wait_for()``,
    ``wait_closed()``, ``heartbeat_age()``, ``pose_age()``, ``link_problem()``."""

    _subs: list[_PoseSubscription]
    _state_changed: asyncio.Event
    _closed: bool
    pose: Pose | None
    last_heartbeat_monotonic: float | None
    dropped: collections.Counter[str]
    limits: SetpointLimits
    config: Any  # LinkConfig

    flavour: Any  # AutopilotFlavour
    attitude_targets: collections.deque
    # when the latest pose was handed to the streams (its datagram may have waited in the
    # socket; ``Pose.received_monotonic_s`` is the arrival, for latency figures)
    _pose_read_monotonic_s: float | None = None

    @property
    def control_role(self) -> str:
        """What the current mode does, flavour-neutral: "external", "hold", "land",
        "takeoff", "other" or "unknown" (see ``mavlink_io.autopilots``)."""
        return self.flavour.role_of(self.flight_mode)

    def _record_attitude_target(self, time_s: float, q: Any, thrust: float) -> None:
        try:
            qt = tuple(float(c) for c in q)
            thrust = float(thrust)
        except (TypeError, ValueError):
            self.dropped["bad_attitude_target"] += 1
            return
        norm = math.sqrt(sum(c * c for c in qt)) if len(qt) == 4 else 0.0
        if not (math.isfinite(time_s) and math.isfinite(thrust) and 0.0 <= thrust <= 1.0
                and math.isfinite(norm) and abs(norm - 1.0) < 1e-2):
            self.dropped["bad_attitude_target"] += 1
            return
        self.attitude_targets.append(AttitudeTarget(time_s, tuple(c / norm for c in qt), thrust))

    def last_attitude_target(self) -> AttitudeTarget | None:
        """The autopilot's latest own attitude + thrust command (None if never seen)."""
        return self.attitude_targets[-1] if self.attitude_targets else None

    def mean_commanded_thrust(self, since_s: float) -> tuple[float, int] | None:
        """Mean ATTITUDE_TARGET thrust over targets stamped >= ``since_s`` (vehicle time),
        with their count; None if there is none."""
        vals = [a.thrust for a in self.attitude_targets if a.time_s >= since_s]
        return (sum(vals) / len(vals), len(vals)) if vals else None

    def drop_counts(self) -> dict[str, int]:
        """All refused input by reason: frames (codec), pose samples, routing."""
        out = collections.Counter(self.transport.dropped)
        out.update(self._assembler.dropped)
        out.update(self.dropped)
        return dict(out)

    # Pose listeners (``add_pose_listener``): called synchronously, no task switch. A backend
    # that reads in batches sets ``_batched`` and calls ``_end_of_batch()`` after each batch:
    # the listeners then see only the newest pose of the batch (like ``poses(maxlen=1)``).
    _pose_listeners: tuple = ()
    #: True where a listener may send setpoints from inside the read (pymavlink backend); the
    #: MAVSDK backend's offboard calls misbehave from inside its message delivery (a failsafe).
    ticks_in_read = False
    _batched = False
    _pending_pose: Pose | None = None

    def add_pose_listener(self, listener: Callable[[Pose], None]) -> None:
        """Call ``listener(pose)`` for every accepted pose, synchronously on the event loop as
        soon as its read ends (the control tick: no task switch between pose and setpoint).
        When several poses arrive in one read, only the newest is given (older ones counted
        ``pose_overrun``). The listener must not block; what it raises is the caller's bug."""
        self._pose_listeners = self._pose_listeners + (listener,)

    def remove_pose_listener(self, listener: Callable[[Pose], None]) -> None:
        self._pose_listeners = tuple(x for x in self._pose_listeners if x is not listener)

    async def wait_closed(self) -> None:
        """Return once the vehicle is closed."""
        while not self._closed:
            self._state_changed.clear()
            await self._state_changed.wait()

    def _publish(self, pose: Pose) -> None:
        self.pose = pose
        self._pose_read_monotonic_s = time.monotonic()
        for sub in self._subs:
            if len(sub.items) == sub.items.maxlen:
                self.dropped["pose_overrun"] += 1
            sub.items.append(pose)
            sub.event.set()
        if self._pose_listeners:
            if not self._batched:
                for listener in self._pose_listeners:
                    listener(pose)
                return
            if self._pending_pose is not None:
                self.dropped["pose_overrun"] += 1
            self._pending_pose = pose

    def _end_of_batch(self) -> None:
        pose = self._pending_pose
        if pose is not None:
            self._pending_pose = None
            for listener in self._pose_listeners:
                listener(pose)

    def _wake_all(self) -> None:
        for sub in self._subs:
            sub.event.set()
        self._state_changed.set()

    def heartbeat_age(self) -> float:
        """Wall seconds since the autopilot's last HEARTBEAT (inf if none yet)."""
        t = self.last_heartbeat_monotonic
        return math.inf if t is None else time.monotonic() - t

    def pose_age(self) -> float:
        """Wall seconds since the last accepted pose was read (inf if none yet)."""
        t = self._pose_read_monotonic_s
        return math.inf if t is None else time.monotonic() - t

    def link_problem(self) -> str | None:
        """None while the link is healthy, else what is wrong: no/late HEARTBEAT beyond
        ``config.heartbeat_timeout_s`` or a pose older than ``config.pose_timeout_s``
        (wall clock)."""
        hb, pose = self.heartbeat_age(), self.pose_age()
        if hb > self.config.heartbeat_timeout_s:
            return (f"heartbeat lost ({hb:.2f} s > {self.config.heartbeat_timeout_s:g} s)"
                    if math.isfinite(hb) else "no heartbeat yet")
        if pose > self.config.pose_timeout_s:
            return (f"pose stale ({pose:.2f} s > {self.config.pose_timeout_s:g} s)"
                    if math.isfinite(pose) else "no pose yet")
        return None

    async def poses(self, maxlen: int = 1) -> AsyncIterator[Pose]:
        """Async stream of poses, one per accepted tick; if the reader falls behind, the
        newest ``maxlen`` are kept (older ones counted ``pose_overrun``). Raises
        ``LinkError`` when the vehicle is closed."""
        sub = _PoseSubscription(maxlen)
        self._subs.append(sub)
        try:
            while True:
                while not sub.items:
                    if self._closed:
                        raise LinkError("vehicle closed")
                    sub.event.clear()
                    await sub.event.wait()
                yield sub.items.popleft()
        finally:
            self._subs.remove(sub)

    async def next_pose(self, timeout_s: float | None = None) -> Pose:
        """The next pose to arrive (``LinkError`` after ``timeout_s`` wall seconds)."""
        gen = self.poses()
        try:
            return await asyncio.wait_for(gen.__anext__(), timeout_s)
        except asyncio.TimeoutError:
            raise LinkError(f"no pose within {timeout_s:g} s") from None
        finally:
            await gen.aclose()

    async def wait_for(self, predicate: Callable[[Any], bool], timeout_s: float,
                       what: str = "condition") -> None:
        """Wait until ``predicate(vehicle)`` holds (``LinkError`` after ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        while not predicate(self):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self._closed:
                raise LinkError(f"timed out after {timeout_s:g} s waiting for {what}")
            self._state_changed.clear()
            try:
                await asyncio.wait_for(self._state_changed.wait(), min(remaining, 0.25))
            except asyncio.TimeoutError:
                pass

    def set_setpoint_limits(self, limits: SetpointLimits) -> None:
        """Replace the bounds of the attitude setpoint guard."""
        self.limits = limits
