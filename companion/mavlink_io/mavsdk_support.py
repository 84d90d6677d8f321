"""What the MAVSDK backend needs besides the vehicle: result codes, landed states, logs."""

from __future__ import annotations

import asyncio
import logging
import math
import time
from typing import Any

__all__ = ["route_mavsdk_logs", "follow_state"]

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
