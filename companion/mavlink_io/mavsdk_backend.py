"""``MavsdkVehicle``: the ``Vehicle`` interface over MAVSDK v4 (native binding).

What goes through MAVSDK: autopilot discovery (``first_autopilot``), stream rates
(``Telemetry.set_rate_*``), state (``Telemetry`` armed / flight mode / landed state / status
text), commands (``Action.arm/disarm/takeoff/land/hold``, ``Offboard.start/stop``; other PX4
modes as DO_SET_MODE through ``MavlinkDirect.send_command``, which waits for the final ack),
setpoints (``Offboard.set_attitude``: roll/pitch/yaw in degrees + thrust, ZYX Euler angles of
our quaternion) and the pose streams' rates. MAVSDK's errors become the same ``CommandError``
(with the MAVSDK result name in ``backend_result``). The pose itself (issue 13) is assembled
from the checked raw LOCAL_POSITION_NED / ATTITUDE_QUATERNION frames our transport hands to
MAVSDK, as in the pymavlink backend (``PoseAssembler``: the autopilot's ``time_boot_ms``):
MAVSDK's JSON delivery of them (``MavlinkDirect``) cost as much CPU as the pymavlink tick.
Once the autopilot is found our codec decodes only HEARTBEAT and ATTITUDE_TARGET. Pose latency
starts at the kernel receive stamp of the pose's datagram and ends when
``Offboard.set_attitude`` returns (before MAVSDK's thread hands the frame to the socket).

The link itself is our ``MavlinkTransport`` bridged into MAVSDK over ``raw://`` (see
``mavsdk_bridge.py``): same URLs, frame observers (.tlog), drop counters, signing.

Differences from the pymavlink backend, by MAVSDK's design: MAVSDK re-sends the last
offboard setpoint at 20 Hz on its own, so a stalled companion does not trigger PX4's
offboard-loss failsafe while the process lives (``close()`` stops offboard); ``set_mode
("OFFBOARD")`` needs a setpoint sent first (MAVSDK refuses with NO_SETPOINT_SET otherwise).
"""

from __future__ import annotations

import asyncio
import collections
import json
import logging
import math
import time
from typing import Any, Callable

from companion.config import LinkConfig
from companion.mavlink_io.discovery import Discovery
from companion.mavlink_io.errors import CommandError, LinkError
from companion.mavlink_io.mavsdk_bridge import RawBridge
from companion.mavlink_io.pose import Pose, PoseAssembler, frame_source
from companion.mavlink_io.autopilots import AutopilotFlavour, flavour_named
from companion.mavlink_io.setpoint import (SetpointLimits, check_attitude_setpoint,
                                           quaternion_to_euler)
from companion.mavlink_io.signing import SigningConfig
from companion.mavlink_io.transport import FrameObserver, MavlinkTransport
from companion.mavlink_io.urls import MavlinkUrl
from companion.mavlink_io.streams import _TARGET_HISTORY, PoseStreams
from companion.mavlink_io.vehicle import signing_from_config
from companion.mavlink_io.mavsdk_support import (_RESULT_TO_MAV, LINK_READ_IDS, follow_state,
                                                  route_mavsdk_logs)

__all__ = ["MavsdkVehicle", "route_mavsdk_logs"]

log = logging.getLogger(__name__)
_LINK_IDS_FOUND = frozenset({0, 83})  # what our codec decodes once the autopilot is found

class MavsdkVehicle(PoseStreams):
    """The MAVSDK backend of the vehicle interface (see module docstring)."""

    backend = "mavsdk"

    def __init__(self, transport: MavlinkTransport, config: LinkConfig,
                 limits: SetpointLimits | None = None, flavour: AutopilotFlavour | None = None) -> None:
        import mavsdk  # the native binding; imported here so the pymavlink path never needs it

        self._mavsdk_mod = mavsdk
        self.config = config
        self.flavour = flavour or flavour_named("px4")
        self.attitude_targets: collections.deque = collections.deque(maxlen=_TARGET_HISTORY)
        self.transport = transport
        self.limits = limits or SetpointLimits()
        self.autopilot: tuple[int, int] | None = None
        self.armed, self.flight_mode, self.landed_state = False, "UNKNOWN", "UNDEFINED"
        self.pose: Pose | None = None
        self.last_heartbeat_monotonic: float | None = None
        self.last_statustext: tuple[float, str] | None = None
        self.dropped: collections.Counter[str] = collections.Counter()
        self._assembler = PoseAssembler("local_position")
        self._subs: list = []  # PoseStreams subscriptions
        self._state_changed = asyncio.Event()
        self._tasks: list[asyncio.Task] = []
        self._closed = False
        self._t0 = time.monotonic()
        self._loop = asyncio.get_running_loop()
        self._core = mavsdk.Mavsdk(mavsdk.Configuration.create_manual(
            config.system_id, config.component_id, True))
        self._bridge = RawBridge(self._core, transport, self._loop)
        transport.codec.wanted = LINK_READ_IDS
        transport.set_message_handler(self._on_link_message)
        transport.add_frame_observer(self._on_frame)
        self._system: Any = None
        self._action = self._offboard = self._telemetry = self._direct = self._param = None
        self._offboard_active = self._setpoints_blocked = False
        # our own check of a consistent HEARTBEAT stream before MAVSDK's discovery
        self._discovery = Discovery(heartbeats=config.discovery_heartbeats,
                                    window_s=config.discovery_window_s,
                                    signed=transport.codec.signing is not None,
                                    target_system=config.target_system)
        self._link_choice: tuple[int, int] | None = None
        self._link_found = asyncio.Event()

    @classmethod
    async def open(cls, url: str | MavlinkUrl, config: LinkConfig | None = None, *,
                   signing: SigningConfig | None = None, frame_observer: FrameObserver | None = None,
                   limits: SetpointLimits | None = None, route_logs: bool = True) -> "MavsdkVehicle":
        """Open the link and start MAVSDK's core on it (``connect()`` waits for PX4).
        ``route_logs``: MAVSDK's log lines go to the ``mavsdk`` Python logger, not stdout."""
        config = config or LinkConfig()
        if route_logs:
            route_mavsdk_logs()
        if signing is None:
            signing = signing_from_config(config)
        transport = await MavlinkTransport.open(url, config.system_id, config.component_id,
                                                signing=signing, dialect=config.dialect)
        if frame_observer is not None:
            transport.add_frame_observer(frame_observer)
        return cls(transport, config, limits)

    def _count(self, reason: str) -> None:
        self.dropped[reason] += 1

    # ------------------------------------------------------------------ link
    def add_frame_observer(self, observer: FrameObserver) -> None:
        self.transport.add_frame_observer(observer)

    def _on_link_message(self, msg: Any) -> None:
        # Link health (the autopilot's HEARTBEAT as decoded by our codec) and the autopilot's
        # own ATTITUDE_TARGET (for the hover thrust and the hand-over).
        mid = msg.get_msgId()
        if self._link_choice is None:
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if mid == 0 and self._discovery.heartbeat(src, msg, time.monotonic()) is not None:
                self._link_choice = src
                self._link_found.set()
                self.transport.codec.wanted = _LINK_IDS_FOUND  # the pose ids: raw from now on
            elif mid in (31, 32, 331):
                self._discovery.pose(src)
        if mid == 0 and msg.autopilot != 8 and (
                self.autopilot is None or msg.get_srcSystem() == self.autopilot[0]):
            self.last_heartbeat_monotonic = time.monotonic()
        elif mid == 83 and self.autopilot is not None and msg.get_srcSystem() == self.autopilot[0]:
            self._record_attitude_target(msg.time_boot_ms / 1000.0, msg.q, msg.thrust)

    def _on_frame(self, direction: str, _wall_s: float, frame: bytes) -> None:
        # The pose from its checked raw frames, as the pymavlink backend reads it (MAVSDK's JSON
        # delivery of the two pose messages cost as much CPU as the whole pymavlink tick).
        mid, src = frame_source(frame)
        if direction != "rx" or (mid != 32 and mid != 31) or self.autopilot is None:
            return
        if src != self.autopilot:
            self._count("other_system")
        elif mid == 31:
            self._assembler.attitude_frame(frame)
        else:
            pose = self._assembler.local_position_frame(frame, self.transport.rx_monotonic_s)
            if pose is not None:
                self._publish(pose)

    async def connect(self, timeout_s: float | None = None) -> None:
        """Discover the autopilot through MAVSDK, set stream rates, start subscriptions."""
        from mavsdk.asyncio import System
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
        from mavsdk.asyncio.plugins.param import ParamAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
        from mavsdk.plugins.offboard import Offboard

        timeout = self.config.connect_timeout_s if timeout_s is None else timeout_s
        started = time.monotonic()
        try:
            await asyncio.wait_for(self._link_found.wait(), timeout)
        except asyncio.TimeoutError:
            raise LinkError(f"no autopilot HEARTBEAT stream on {self.transport.url.text} within "
                            f"{timeout:g} s") from None
        timeout = max(1.0, timeout - (time.monotonic() - started))
        fut = self._loop.create_future()

        def found(system: Any) -> None:
            self._loop.call_soon_threadsafe(lambda: fut.done() or fut.set_result(system))

        handle = self._core.first_autopilot_async(timeout, found)
        try:
            raw = await asyncio.wait_for(fut, timeout + 1.0)
        except asyncio.TimeoutError:
            raw = None
        finally:
            self._core.cancel_first_autopilot(handle)
        if raw is None:
            raise LinkError(f"MAVSDK found no autopilot on {self.transport.url.text} within "
                            f"{timeout:g} s")
        self._system = System(raw)
        sysid = await self._system.get_system_id()
        if sysid != self._link_choice[0]:
            raise LinkError(f"MAVSDK found system {sysid}, but the consistent HEARTBEAT "
                            f"stream is system {self._link_choice[0]}")
        self.autopilot = (sysid, 1)
        self._action = ActionAsync(self._system)
        # One Offboard plugin object (MAVSDK keeps the setpoint per object): the sync one,
        # so set_attitude is a direct call; start/stop run in an executor.
        self._offboard, self._telemetry = Offboard(raw), TelemetryAsync(self._system)
        self._direct, self._param = MavlinkDirectAsync(self._system), ParamAsync(self._system)
        self._tasks.append(self._loop.create_task(follow_state(self)))
        await self._set_rates()

    async def _set_rates(self) -> None:
        tel = self._telemetry
        for name, call, rate in (
                ("position_velocity_ned", tel.set_rate_position_velocity_ned,
                 self.config.pose_rate_hz),
                ("attitude_quaternion", tel.set_rate_attitude_quaternion, self.config.pose_rate_hz),
                ("landed_state", tel.set_rate_landed_state, self.config.status_rate_hz)):
            try:
                await call(rate)
            except Exception as exc:  # noqa: BLE001 - a refused rate is logged, not fatal
                self._count("stream_request_failed")
                log.warning("MAVSDK set_rate_%s failed: %s", name, exc)

    # ------------------------------------------------------------------ state
    def stats(self) -> dict[str, Any]:
        codec = self.transport.codec
        return {"rx_frames": codec.rx_frames, "tx_frames": codec.tx_frames,
                "poses": self._assembler.accepted, "to_mavsdk": self._bridge.to_mavsdk,
                "from_mavsdk": self._bridge.to_vehicle, "link": dict(self.transport.counters),
                "dropped": self.drop_counts()}

    # ------------------------------------------------------------------ commands
    async def _in_thread(self, fn: Callable[[], Any]) -> Any:
        return await self._loop.run_in_executor(None, fn)

    def _need(self) -> None:
        if self._system is None:
            raise LinkError("no autopilot discovered yet (call connect() first)")

    async def _call(self, command: int, name: str, coro: Any) -> Any:
        started = time.monotonic()
        try:
            return await coro
        except self._mavsdk_mod.MavsdkError as exc:
            result = getattr(exc, "result", None)
            rname = getattr(result, "name", str(result))
            text = self.last_statustext
            raise CommandError(command, name, _RESULT_TO_MAV.get(rname), 
                               text[1] if text and text[0] >= started else None,
                               backend_result=rname) from exc

    async def arm(self) -> None:
        self._need()
        await self._call(400, "arm", self._action.arm())

    async def disarm(self, force: bool = False) -> None:
        self._need()
        await self._call(400, "disarm", self._action.kill() if force else self._action.disarm())

    async def takeoff(self, altitude_m: float) -> None:
        """Action.set_takeoff_altitude then Action.takeoff (PX4 AUTO.TAKEOFF)."""
        if not (isinstance(altitude_m, (int, float)) and math.isfinite(altitude_m)
                and 0.0 < altitude_m <= 1000.0):
            raise ValueError(f"takeoff altitude {altitude_m!r} m must be in (0, 1000]")
        self._need()
        await self._call(22, "set takeoff altitude",
                         self._action.set_takeoff_altitude(float(altitude_m)))
        await self._call(22, "takeoff", self._action.takeoff())

    async def _leave_offboard(self) -> bool:
        """Stop MAVSDK's 20 Hz setpoint resending (Offboard.stop, which also switches PX4
        to Hold). True if offboard was active."""
        if not self._offboard_active:
            return False
        self._offboard_active = False
        self._setpoints_blocked = True  # a later set_attitude would restart the resending
        await self._call(176, "offboard stop", self._in_thread(self._offboard.stop))
        return True

    async def land(self) -> None:
        """Action.land (after Offboard.stop if offboard was active: OFFBOARD -> Hold -> Land)."""
        self._need()
        await self._leave_offboard()
        await self._call(21, "land", self._action.land())

    async def hold(self) -> None:
        """Offboard.stop if offboard is active (it ends in Hold), else Action.hold."""
        self._need()
        if not await self._leave_offboard():
            await self._call(176, "hold", self._action.hold())

    async def start_external_control(self) -> None:
        """Hand the vehicle to the streamed setpoints (Offboard.start; send one first)."""
        await self.set_mode(self.flavour.mode_for("external"))

    async def read_param(self, name: str, timeout_s: float | None = None) -> float:
        """A float parameter through MAVSDK's Param plugin (PARAM_REQUEST_READ ->
        PARAM_VALUE); ``CommandError`` if refused or not answered within ``timeout_s``."""
        self._need()
        timeout = self.config.command_timeout_s * (self.config.command_retries + 1) \
            if timeout_s is None else timeout_s
        try:
            return float(await asyncio.wait_for(
                self._call(0, f"PARAM_REQUEST_READ {name}", self._param.get_param_float(name)),
                timeout))
        except asyncio.TimeoutError:
            raise CommandError(0, f"PARAM_REQUEST_READ {name}", None,
                               detail="no PARAM_VALUE answer") from None

    async def set_mode(self, mode: str) -> None:
        """External control -> Offboard.start; hold/land/takeoff/RTL -> Action; else
        DO_SET_MODE (mode numbers from the flavour)."""
        main, sub = self.flavour.encode_mode(mode)
        self._need()
        name = f"set_mode {mode}"
        fl = self.flavour
        role = {fl.encode_mode(fl.mode_for(r)): r for r in ("external", "hold", "land", "takeoff")}
        wanted = role.get((main, sub))
        if wanted == "external":
            self._setpoints_blocked = False
            await self._call(176, name, self._in_thread(self._offboard.start))
            self._offboard_active = True
            return
        if await self._leave_offboard() and wanted == "hold":
            return  # Offboard.stop already switched to Hold
        actions = {"hold": self._action.hold, "land": self._action.land,
                   "takeoff": self._action.takeoff}
        if wanted in actions:
            await self._call(176, name, actions[wanted]())
            return
        await self.command_long(176, (1.0, float(main), float(sub)), name)

    async def command_long(self, command: int, params: tuple[float, ...], name: str,
                           timeout_s: float | None = None, retries: int | None = None) -> Any:
        """COMMAND_LONG through MavlinkDirect.send_command (MAVSDK retries and waits)."""
        from mavsdk.plugins.mavlink_direct import MavlinkMessage

        self._need()
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        fields = {"target_system": self.autopilot[0], "target_component": self.autopilot[1],
                  "command": int(command), "confirmation": 0,
                  **{f"param{i + 1}": (None if math.isnan(v) else v) for i, v in enumerate(p)}}
        msg = MavlinkMessage("COMMAND_LONG", self.config.system_id, self.config.component_id,
                             self.autopilot[0], self.autopilot[1], json.dumps(fields))
        ack = await self._call(command, name, self._direct.send_command(msg))
        try:
            result = int(json.loads(ack.fields_json).get("result"))
        except (ValueError, TypeError, AttributeError):
            raise CommandError(command, name, None, detail="unreadable COMMAND_ACK") from None
        if result != 0:
            text = self.last_statustext
            raise CommandError(command, name, result, text[1] if text else None)
        return ack

    # ------------------------------------------------------------------ setpoints
    def send_attitude_target(self, q_wxyz: Any, thrust: float,
                             time_s: float | None = None) -> bool:
        """Offboard.set_attitude with the guard of the pymavlink backend (``time_s`` unused:
        MAVSDK stamps SET_ATTITUDE_TARGET itself).

        After offboard was left (``hold``, ``land``, another mode) setpoints are dropped
        (False, counted ``setpoint_after_offboard``) until ``set_mode("OFFBOARD")``: MAVSDK
        would otherwise resend the last one at 20 Hz indefinitely. On re-entry MAVSDK flies
        the last setpoint sent before leaving until the next one arrives.
        """
        q, thrust = check_attitude_setpoint(q_wxyz, thrust, self.limits)
        if self._offboard is None:
            raise LinkError("no autopilot discovered yet (call connect() first)")
        if self._setpoints_blocked:
            self._count("setpoint_after_offboard")
            return False
        from mavsdk.plugins.offboard import Attitude

        roll, pitch, yaw = quaternion_to_euler(q)
        try:
            self._offboard.set_attitude(Attitude(math.degrees(roll), math.degrees(pitch),
                                                      math.degrees(yaw), thrust))
        except self._mavsdk_mod.MavsdkError:
            self._count("setpoint_send_failed")
            return False
        return True

    # ------------------------------------------------------------------ closing
    async def close(self) -> None:
        """Stop offboard resending, subscriptions, the MAVSDK core and the link."""
        if self._closed:
            return
        self._closed = True
        if self._offboard_active and self._offboard is not None:
            try:
                await asyncio.wait_for(self._in_thread(self._offboard.stop), 1.0)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
        for task in self._tasks:
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        self._wake_all()
        self._bridge.close()
        await self._loop.run_in_executor(None, self._core.destroy)
        self.transport.close()

    async def __aenter__(self) -> "MavsdkVehicle":
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
