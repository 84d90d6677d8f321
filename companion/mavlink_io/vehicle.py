"""``Vehicle``: one autopilot (PX4 flavour by default) seen through pymavlink over asyncio.

The companion is an onboard computer (MAV_TYPE_ONBOARD_CONTROLLER, component 191 by default)
that sends HEARTBEAT at ``heartbeat_rate_hz``. The autopilot is found by ``discovery.py`` (a
consistent HEARTBEAT stream of a real autopilot, or the configured ``target_system``);
afterwards only that (system, component) is listened to and everything else is counted
``other_system``. ``connect()`` waits for it and asks for LOCAL_POSITION_NED
and ATTITUDE_QUATERNION (or ODOMETRY) at ``pose_rate_hz`` and EXTENDED_SYS_STATE and
HOME_POSITION at ``status_rate_hz`` with MAV_CMD_SET_MESSAGE_INTERVAL.

Pose (see ``pose.py`` for assembly and validity): ``async for pose in vehicle.poses()``;
``vehicle.pose`` is the latest one. Vehicle time (``Pose.time_s``) comes from the autopilot's
``time_boot_ms``/``time_usec``; ``Pose.received_monotonic_s`` is the kernel receive stamp of
its datagram (``mavwire.rxtime``: latency starts at the socket); the wall clock is otherwise
only used for link health (``heartbeat_age()``, ``pose_age()``) and command timeouts.

Decoding: only ``READ_IDS`` (and ODOMETRY with ``pose_source="odometry"``) are decoded; every
other frame takes the codec's fast path (checked, counted in ``rx_unread``, no Python object;
the ``.tlog`` still gets it). With ``pose_source="local_position"`` LOCAL_POSITION_NED and
ATTITUDE_QUATERNION take it too and are read from their checked frames with one ``struct``
unpack each; a listener of other ids (``add_message_listener(listener, ids)``) gets them decoded. Unsigned setpoints are packed
straight from their values (``mavwire.packing``), signed ones by the codec.

Commands (``arm``, ``disarm``, ``set_mode``, ``takeoff``, ``land``, ``hold``, ``command_long``)
are awaitables that return on MAV_RESULT_ACCEPTED, else raise ``CommandError`` (``commands.py``). ``send_attitude_target`` is synchronous and cheap; its input
goes through ``check_attitude_setpoint`` first. COMMAND_LONG parameters use NaN only where
MAVLink defines NaN as "current/default" (takeoff/land position and yaw).
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
import time
from typing import Any, Callable

from companion.config import LinkConfig
from companion.mavlink_io.commands import CommandSender
from companion.mavlink_io.errors import LinkError
from companion.mavlink_io.discovery import Discovery
from companion.mavlink_io.params import ParamClient
from companion.mavlink_io.pose import Pose, PoseAssembler, frame_source
from companion.mavlink_io.autopilots import AutopilotFlavour, flavour_named
from companion.mavlink_io.setpoint import SetpointLimits, check_attitude_setpoint
from companion.mavlink_io.signing import SigningConfig
from companion.mavlink_io.streams import _TARGET_HISTORY, PoseStreams, signing_from_config
from companion.mavlink_io.transport import FrameObserver, MavlinkTransport
from companion.mavlink_io.urls import MavlinkUrl
from mavwire.packing import FrameWriter

__all__ = ["Vehicle", "signing_from_config", "LANDED_STATES", "READ_IDS"]

log = logging.getLogger(__name__)
NAN = float("nan")
LANDED_STATES = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}
_MAV_AUTOPILOT_INVALID, _MAV_TYPE_GCS, _MAV_TYPE_ONBOARD_CONTROLLER = 8, 6, 18
_ARMED_FLAG = 128
# message ids (common.xml)
_HEARTBEAT, _STATUSTEXT, _COMMAND_ACK, _LPN, _ATT_Q, _ATTITUDE_TARGET = 0, 253, 77, 32, 31, 83
_ODOMETRY, _EXT_SYS_STATE, _HOME_POSITION, _GPI, _PARAM_VALUE = 331, 245, 242, 33, 22
_RAW_POSE_IDS = frozenset({_LPN, _ATT_Q})
#: Message ids the vehicle reads (everything else takes the codec's fast path).
READ_IDS = frozenset({_HEARTBEAT, _STATUSTEXT, _COMMAND_ACK, _EXT_SYS_STATE, _HOME_POSITION,
                      _GPI, _PARAM_VALUE, _ATTITUDE_TARGET}) | _RAW_POSE_IDS


class Vehicle(PoseStreams):
    """The pymavlink backend of the vehicle interface (see module docstring)."""

    backend, ticks_in_read = "pymavlink", True   # the control tick may run inside a read

    def __init__(self, transport: MavlinkTransport, config: LinkConfig | None = None,
                 limits: SetpointLimits | None = None,
                 flavour: AutopilotFlavour | None = None) -> None:
        self.config = config or LinkConfig()
        self.flavour = flavour or flavour_named("px4")
        self.transport = transport
        self.dialect = transport.codec.dialect
        self.limits = limits or SetpointLimits()
        self.autopilot: tuple[int, int] | None = None
        self.autopilot_type: int | None = None
        self.armed = False
        self.custom_mode = 0
        self.flight_mode = "UNKNOWN"
        self.landed_state = "UNDEFINED"
        self.home_amsl_m: float | None = None
        self.pose: Pose | None = None
        self.last_heartbeat_monotonic: float | None = None
        self.last_statustext: tuple[float, str] | None = None
        self.dropped: collections.Counter[str] = collections.Counter()
        self.attitude_targets: collections.deque = collections.deque(maxlen=_TARGET_HISTORY)
        self._assembler = PoseAssembler(self.config.pose_source)
        self._subs: list = []  # PoseStreams subscriptions
        self._listeners: list[Callable[[Any], None]] = []
        self._state_changed = asyncio.Event()
        self._discovered = asyncio.Event()
        self._discovery = Discovery(heartbeats=self.config.discovery_heartbeats,
                                    window_s=self.config.discovery_window_s,
                                    signed=transport.codec.signing is not None,
                                    target_system=self.config.target_system)
        self._t0 = time.monotonic()
        self._closed = False
        self._commands = CommandSender(
            self.dialect, transport.send, self._target, lambda: self.last_statustext,
            self.config.command_timeout_s, self.config.command_retries,
            self.config.command_in_progress_timeout_s)
        self._param_client = ParamClient(self.dialect, transport.send, self._target, self.config)
        self._raw_pose = self.config.pose_source == "local_position"
        transport.codec.wanted = READ_IDS - _RAW_POSE_IDS if self._raw_pose else READ_IDS | {_ODOMETRY}
        transport.set_message_handler(self._on_message)
        transport.add_frame_observer(self._on_frame)
        if isinstance(transport, MavlinkTransport):  # listeners: newest pose of each read
            self._batched = True
            transport.set_batch_end_handler(self._end_of_batch)
        self._writer = FrameWriter(transport.codec.mav) if transport.codec.signing is None else None
        self._sat = self.dialect.MAVLink_set_attitude_target_message
        self._heartbeat_task = asyncio.get_running_loop().create_task(self._heartbeat_loop())

    @classmethod
    async def open(cls, url: str | MavlinkUrl, config: LinkConfig | None = None, *,
                   signing: SigningConfig | None = None, frame_observer: FrameObserver | None = None,
                   limits: SetpointLimits | None = None) -> "Vehicle":
        """Open the link (no waiting for the autopilot; call ``connect()`` for that).

        ``signing`` overrides the key named in ``config``; ``frame_observer(dir, wall_s, frame)``
        sees every frame (e.g. ``TlogWriter.observe``).
        """
        config = config or LinkConfig()
        if signing is None:
            signing = signing_from_config(config)
        transport = await MavlinkTransport.open(url, config.system_id, config.component_id,
                                                signing=signing, dialect=config.dialect)
        if frame_observer is not None:
            transport.add_frame_observer(frame_observer)
        return cls(transport, config, limits)

    # ------------------------------------------------------------------ link
    def add_frame_observer(self, observer: FrameObserver) -> None:
        """``observer(direction, wall_time_s, frame)`` for every frame in and out (.tlog)."""
        self.transport.add_frame_observer(observer)

    def add_message_listener(self, listener: Callable[[Any], None],
                             ids: frozenset[int] | None = None) -> None:
        """``listener(msg)`` for every accepted message from the autopilot (pymavlink obj)
        whose id is decoded: ``READ_IDS`` plus ``ids`` (``None``: decode every id)."""
        codec = self.transport.codec
        wanted = None if ids is None or codec.wanted is None else codec.wanted | frozenset(ids)
        if wanted is None or wanted & _RAW_POSE_IDS:
            self._raw_pose = False   # the pose ids are decoded again: _on_message takes them
            wanted = None if wanted is None else wanted | _RAW_POSE_IDS
        codec.wanted = wanted
        self._listeners.append(listener)

    def _target(self) -> tuple[int, int]:
        if self.autopilot is None:
            raise LinkError("no autopilot discovered yet (call connect() first)")
        return self.autopilot

    def _send_heartbeat(self) -> None:
        self.transport.send(self.dialect.MAVLink_heartbeat_message(
            _MAV_TYPE_ONBOARD_CONTROLLER, _MAV_AUTOPILOT_INVALID, 0, 0, 4, 3))  # MAV_STATE_ACTIVE

    async def _heartbeat_loop(self) -> None:
        period = 1.0 / self.config.heartbeat_rate_hz
        while not self._closed:
            self._send_heartbeat()
            await asyncio.sleep(period)

    async def connect(self, timeout_s: float | None = None) -> None:
        """Wait for the autopilot (``LinkError`` on timeout), then request the streams."""
        await self.wait_autopilot(timeout_s)
        await self.request_streams()

    async def wait_autopilot(self, timeout_s: float | None = None) -> tuple[int, int]:
        """(system id, component id) of the autopilot, waiting for its first HEARTBEAT."""
        timeout = self.config.connect_timeout_s if timeout_s is None else timeout_s
        try:
            await asyncio.wait_for(self._discovered.wait(), timeout)
        except asyncio.TimeoutError:
            raise LinkError(f"no autopilot HEARTBEAT on {self.transport.url.text} within "
                            f"{timeout:g} s") from None
        assert self.autopilot is not None
        return self.autopilot

    async def request_streams(self) -> dict[str, bool]:
        """Ask for the pose and status streams; returns which requests were accepted."""
        pose_ids = ([_ODOMETRY, _ATT_Q] if self.config.pose_source == "odometry"
                    else [_LPN, _ATT_Q])
        wanted = [(i, self.config.pose_rate_hz) for i in pose_ids] + [
            (i, self.config.status_rate_hz) for i in (_EXT_SYS_STATE, _HOME_POSITION)]
        results = await asyncio.gather(
            *(self.set_message_interval(i, r) for i, r in wanted), return_exceptions=True)
        out = {}
        for (msg_id, _), res in zip(wanted, results):
            name = self.dialect.mavlink_map[msg_id].msgname
            out[name] = not isinstance(res, BaseException)
            if isinstance(res, BaseException):
                self.dropped["stream_request_failed"] += 1
                log.warning("stream request for %s failed: %s", name, res)
        return out

    async def set_message_interval(self, msg_id: int, rate_hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL (511): ``msg_id`` at ``rate_hz`` (0 stops it)."""
        if not math.isfinite(rate_hz) or rate_hz < 0:
            raise ValueError(f"stream rate {rate_hz!r} Hz must be finite and >= 0")
        interval_us = -1.0 if rate_hz == 0 else 1e6 / rate_hz
        await self.command_long(511, (msg_id, interval_us), f"SET_MESSAGE_INTERVAL {msg_id}")

    # ------------------------------------------------------------------ receiving
    def _on_frame(self, direction: str, _wall_s: float, frame: bytes) -> None:
        """LOCAL_POSITION_NED / ATTITUDE_QUATERNION from their checked, undecoded frames."""
        if direction != "rx" or not self._raw_pose:
            return
        mid = frame[7] | (frame[8] << 8) | (frame[9] << 16) if frame[0] == 0xFD else frame[5]
        if (mid == _LPN or mid == _ATT_Q) and self._from_autopilot(mid, frame_source(frame)[1], None):
            if mid == _ATT_Q:
                self._assembler.attitude_frame(frame)
                return
            pose = self._assembler.local_position_frame(frame, self.transport.rx_monotonic_s)
            if pose is not None:
                self._publish(pose)

    def _from_autopilot(self, mid: int, src: tuple[int, int], msg: Any) -> bool:
        """Discovery while the autopilot is unknown; True for what the autopilot sent."""
        if self.autopilot is None:
            if mid == _HEARTBEAT:
                self._discover(msg, src)
            elif mid in (_LPN, _ODOMETRY, _ATT_Q):
                self._discovery.pose(src)
        if self.autopilot is None:
            self.dropped["before_discovery"] += 1
            return False
        if src != self.autopilot:
            self.dropped["other_system"] += 1
            return False
        return True

    def _on_message(self, msg: Any) -> None:
        mid = msg.get_msgId()  # not msg.id: STATUSTEXT has a field named "id"
        if not self._from_autopilot(mid, (msg.get_srcSystem(), msg.get_srcComponent()), msg):
            return
        if mid == _LPN or mid == _ODOMETRY:
            now = self.transport.rx_monotonic_s  # the datagram's kernel receive stamp
            pose = (self._assembler.local_position(msg, now) if mid == _LPN
                    else self._assembler.odometry(msg, now))
            if pose is not None:
                self._publish(pose)
        elif mid == _ATT_Q:
            self._assembler.attitude(msg)
        elif mid == _HEARTBEAT:
            self._on_heartbeat(msg)
        elif mid == _COMMAND_ACK:
            if (msg.target_system not in (0, self.config.system_id)
                    or msg.target_component not in (0, self.config.component_id)):
                self.dropped["ack_not_for_us"] += 1
            else:
                self._commands.on_ack(msg)
        elif mid == _STATUSTEXT:
            text = "".join(c for c in str(msg.text) if c.isprintable())[:200]
            self.last_statustext = (time.monotonic(), text)
        elif mid == _EXT_SYS_STATE:
            self.landed_state = LANDED_STATES.get(msg.landed_state, "UNDEFINED")
            self._state_changed.set()
        elif mid == _HOME_POSITION:
            self.home_amsl_m = msg.altitude / 1000.0
        elif mid == _GPI and self.home_amsl_m is None:
            self.home_amsl_m = (msg.alt - msg.relative_alt) / 1000.0
        elif mid == _ATTITUDE_TARGET:
            self._record_attitude_target(msg.time_boot_ms / 1000.0, msg.q, msg.thrust)
        elif mid == _PARAM_VALUE:
            self._param_client.on_value(msg)
        for listener in self._listeners:
            listener(msg)

    def _discover(self, msg: Any, src: tuple[int, int]) -> None:
        if self._discovery.heartbeat(src, msg, time.monotonic()) is None:
            return
        self.autopilot = src
        self.autopilot_type = msg.autopilot
        log.info("autopilot found: system %d component %d", *src)
        self._discovered.set()
        self._send_heartbeat()  # let it know us at once (the peer may be new)

    def _on_heartbeat(self, msg: Any) -> None:
        self.last_heartbeat_monotonic = time.monotonic()
        self.armed = bool(msg.base_mode & _ARMED_FLAG)
        self.custom_mode = msg.custom_mode
        self.flight_mode = self.flavour.decode_mode(msg.custom_mode)
        self._state_changed.set()

    # ------------------------------------------------------------------ state
    def stats(self) -> dict[str, Any]:
        """Counters for logs and reports."""
        codec = self.transport.codec
        return {"rx_frames": codec.rx_frames, "rx_unread": codec.rx_unread,
                "tx_frames": codec.tx_frames,
                "poses": self._assembler.accepted, "commands_sent": self._commands.sent,
                "commands_retransmitted": self._commands.retransmitted,
                "link": dict(self.transport.counters), "dropped": self.drop_counts()}

    # ------------------------------------------------------------------ commands
    async def command_long(self, command: int, params: tuple[float, ...], name: str,
                           timeout_s: float | None = None, retries: int | None = None) -> Any:
        """Send a COMMAND_LONG and wait for its ack (see ``commands.py``)."""
        self._target()
        return await self._commands.run(command, params, name, timeout_s, retries)

    async def arm(self) -> None:
        """MAV_CMD_COMPONENT_ARM_DISARM (400), param1 = 1."""
        await self.command_long(400, (1.0,), "arm")

    async def disarm(self, force: bool = False) -> None:
        """MAV_CMD_COMPONENT_ARM_DISARM (400), param1 = 0 (param2 = 21196 forces it)."""
        await self.command_long(400, (0.0, 21196.0 if force else 0.0), "disarm")

    async def set_mode(self, mode: str) -> None:
        """MAV_CMD_DO_SET_MODE (176) with the flavour's custom main/sub mode of ``mode``."""
        main, sub = self.flavour.encode_mode(mode)
        await self.command_long(176, (1.0, float(main), float(sub)), f"set_mode {mode}")

    async def hold(self) -> None:
        """Switch to the flavour's hold mode (PX4: AUTO.LOITER)."""
        await self.set_mode(self.flavour.mode_for("hold"))

    async def start_external_control(self) -> None:
        """Hand the vehicle to the streamed setpoints (PX4: OFFBOARD); stream them first."""
        await self.set_mode(self.flavour.mode_for("external"))

    async def land(self) -> None:
        """MAV_CMD_NAV_LAND (21) at the current position."""
        await self.command_long(21, (0.0, 0.0, 0.0, NAN, NAN, NAN, NAN), "land")

    async def takeoff(self, altitude_m: float) -> None:
        """MAV_CMD_NAV_TAKEOFF (22) to ``altitude_m`` above home. PX4 reads param7 as AMSL:
        with a known home altitude (HOME_POSITION or GLOBAL_POSITION_INT) we send home +
        altitude, else set the flavour's take-off altitude parameter (PX4: MIS_TAKEOFF_ALT)
        and send NaN (the autopilot then climbs that far above home)."""
        if not (isinstance(altitude_m, (int, float)) and math.isfinite(altitude_m)
                and 0.0 < altitude_m <= 1000.0):
            raise ValueError(f"takeoff altitude {altitude_m!r} m must be in (0, 1000]")
        if self.home_amsl_m is not None and math.isfinite(self.home_amsl_m):
            alt = self.home_amsl_m + float(altitude_m)
        else:
            await self.set_param(self.flavour.takeoff_altitude_param, float(altitude_m))
            alt = NAN
        await self.command_long(22, (0.0, 0.0, 0.0, NAN, NAN, NAN, alt), "takeoff")

    async def read_param(self, name: str, timeout_s: float | None = None) -> float:
        """PARAM_REQUEST_READ ``name``; the PARAM_VALUE's value (``CommandError`` if none)."""
        return await self._param_client.read(name, timeout_s)

    async def set_param(self, name: str, value: float, timeout_s: float | None = None) -> float:
        """PARAM_SET a REAL32 parameter; the PARAM_VALUE echo's value (with retries)."""
        return await self._param_client.set(name, value, timeout_s)

    # ------------------------------------------------------------------ setpoints
    def send_attitude_target(self, q_wxyz: Any, thrust: float,
                             time_s: float | None = None) -> bool:
        """SET_ATTITUDE_TARGET, type_mask 7 (body rates ignored): attitude + thrust.

        ``q_wxyz``: unit quaternion body FRD -> NED; ``thrust``: normalized 0..1;
        ``time_s``: time stamp for ``time_boot_ms`` (e.g. the pose's vehicle time; default
        our own time since start). Raises ``SetpointError`` (ValueError) for anything the
        guard refuses; returns False if the link has no peer yet.
        """
        q, thrust = check_attitude_setpoint(q_wxyz, thrust, self.limits)
        if self.autopilot is None:
            raise LinkError("no autopilot discovered yet (call connect() first)")
        t = time.monotonic() - self._t0 if time_s is None else time_s
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"setpoint time {time_s!r} s must be finite and >= 0")
        ms, (sys_id, comp_id), tr = int(t * 1000.0) & 0xFFFFFFFF, self.autopilot, self.transport
        if self._writer is None or tr.closed or tr.peer is None:  # signed: the codec signs
            return tr.send(self._sat(ms, sys_id, comp_id, 7, q, 0.0, 0.0, 0.0, thrust))
        tr.codec.tx_frames += 1
        return tr.send_frame(self._writer.frame(self._sat, ms, q[0], q[1], q[2], q[3], 0.0, 0.0,
                                                0.0, thrust, sys_id, comp_id, 7))

    # ------------------------------------------------------------------ closing
    async def close(self) -> None:
        """Stop the heartbeat, fail waiting commands, close the link; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._heartbeat_task.cancel()
        try:
            await self._heartbeat_task
        except (asyncio.CancelledError, Exception):  # noqa: BLE001
            pass
        self._commands.close()
        self._wake_all()
        self.transport.close()

    async def __aenter__(self) -> "Vehicle":
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()
