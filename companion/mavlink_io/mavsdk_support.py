"""What the MAVSDK backend needs besides the vehicle: result codes, landed states, logs."""

from __future__ import annotations

import asyncio
import collections
import logging
import math
import json
import time
from types import SimpleNamespace
from typing import Any

__all__ = ["route_mavsdk_logs", "follow_state", "follow_pose", "PoseArrivals", "LINK_READ_IDS"]

#: Ids our codec decodes for the MAVSDK backend: HEARTBEAT, ATTITUDE_TARGET and the pose ids
#: discovery counts; every other frame reaches MAVSDK as raw bytes only (codec fast path).
LINK_READ_IDS = frozenset({0, 83, 31, 32, 331})

#: MAVSDK ActionResult / OffboardResult / MavlinkDirectResult name -> MAV_RESULT (None: no ack).
_RESULT_TO_MAV = {"COMMAND_DENIED": 2, "COMMAND_DENIED_LANDED_STATE_UNKNOWN": 2,
                  "COMMAND_DENIED_NOT_LANDED": 2, "BUSY": 1, "UNSUPPORTED": 3, "FAILED": 4}
_LANDED = {"UNKNOWN": "UNDEFINED", "ON_GROUND": "ON_GROUND", "IN_AIR": "IN_AIR",
           "TAKING_OFF": "TAKEOFF", "LANDING": "LANDING"}


def _num(value: Any) -> float:
    """A JSON number as float; anything else (null, string) as NaN so validation drops it."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else math.nan


def route_mavsdk_logs(logger_name: str = "mavsdk") -> None:
    """Send MAVSDK core's log lines to Python ``logging`` instead of stdout.

    MAVSDK's log sink is process-wide (its own global), so this affects every MAVSDK
    instance in the process; calling it again is harmless.
    """
    import mavsdk

    logger = logging.getLogger(logger_name)
    levels = {0: logging.DEBUG, 1: logging.INFO, 2: logging.WARNING, 3: logging.ERROR}

    def sink(level: Any, message: str, file: str | None, line: int) -> bool:
        logger.log(levels.get(int(level), logging.INFO), "%s", message)
        return True  # suppress MAVSDK's own printing

    mavsdk.log_subscribe(sink)


async def follow_state(vehicle) -> None:
    """Armed, flight mode, landed state and status text of ``vehicle`` (a ``MavsdkVehicle``)
    from MAVSDK's telemetry subscriptions; runs until cancelled."""
    async def armed() -> None:
        async for value in vehicle._telemetry.subscribe_armed():
            vehicle.armed = bool(value)
            vehicle._state_changed.set()

    async def mode() -> None:
        async for value in vehicle._telemetry.subscribe_flight_mode():
            vehicle.flight_mode = vehicle.flavour.mode_from_mavsdk(value.name)
            vehicle._state_changed.set()

    async def landed() -> None:
        async for value in vehicle._telemetry.subscribe_landed_state():
            vehicle.landed_state = _LANDED.get(value.name, "UNDEFINED")
            vehicle._state_changed.set()

    async def text() -> None:
        async for value in vehicle._telemetry.subscribe_status_text():
            clean = "".join(c for c in str(value.text) if c.isprintable())[:200]
            vehicle.last_statustext = (time.monotonic(), clean)

    await asyncio.gather(armed(), mode(), landed(), text())


async def follow_pose(vehicle, name: str) -> None:
    """LOCAL_POSITION_NED / ATTITUDE_QUATERNION of ``vehicle`` (a ``MavsdkVehicle``) as
    MavlinkDirect delivers them (JSON), into its pose assembler; runs until cancelled."""
    async for m in vehicle._direct.subscribe_message(name):
        if vehicle.autopilot is None or (m.system_id, m.component_id) != vehicle.autopilot:
            vehicle._count("other_system")
            continue
        try:
            f = json.loads(m.fields_json)
            if name == "ATTITUDE_QUATERNION":
                vehicle._assembler.attitude(SimpleNamespace(
                    time_boot_ms=int(f["time_boot_ms"]), q1=_num(f.get("q1")),
                    q2=_num(f.get("q2")), q3=_num(f.get("q3")), q4=_num(f.get("q4"))))
                continue
            msg = SimpleNamespace(time_boot_ms=int(f["time_boot_ms"]),
                                  **{k: _num(f.get(k)) for k in ("x", "y", "z",
                                                                 "vx", "vy", "vz")})
        except (ValueError, KeyError, TypeError):
            vehicle._count("bad_json")
            continue
        arrived = vehicle._pose_rx.take(m.system_id, msg.time_boot_ms)
        pose = vehicle._assembler.local_position(
            msg, time.monotonic() if arrived is None else arrived)
        if pose is not None:
            vehicle._publish(pose)


class PoseArrivals:
    """Socket arrival times of LOCAL_POSITION_NED frames, by (system id, ``time_boot_ms``),
    until MAVSDK delivers the same message (the oldest are forgotten past ``keep``)."""

    def __init__(self, keep: int = 64) -> None:
        self._keep = keep
        self._at: collections.OrderedDict[tuple[int, int], float] = collections.OrderedDict()

    def arrived(self, system_id: int, time_boot_ms: int, monotonic_s: float) -> None:
        """The frame stamped ``time_boot_ms`` reached the socket at ``monotonic_s``."""
        self._at[(system_id, time_boot_ms)] = monotonic_s
        if len(self._at) > self._keep:
            self._at.popitem(last=False)

    def take(self, system_id: int, time_boot_ms: int) -> float | None:
        """The arrival of that frame (forgotten afterwards), or None if unseen."""
        return self._at.pop((system_id, time_boot_ms), None)
