"""What the connect phase reads from the vehicle before arming (issue 19).

* ``read_limits``: the vehicle's limits (the flavour's ``limit_params``, PX4 ``MPC_XY_VEL_MAX``,
  ``MPC_ACC_HOR``, ``MPC_TILTMAX_AIR``, ``MPC_Z_VEL_MAX_UP`` / ``_DN``) read with
  ``vehicle.read_param``; the follower's settings that ask more are capped (an event says which)
  and the limits go to the outcome (``report.json``: ``vehicle_limits``).
* ``place_from_home``: a georeferenced map given without ``--home`` is placed in the local NED
  frame of the home the vehicle reports (``HOME_POSITION``, else ``GLOBAL_POSITION_INT`` and the
  local position); the placement, with its projection error, is logged and goes to the outcome
  (``map_placement``). No home within ``mission.home_timeout_s``: ``LinkError`` on the ground.
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import time

from companion.follower.limits import VehicleLimits, limit_follower
from companion.geo.vehicle_home import HOME_IDS, HomeWatcher, placement_record
from companion.mavlink_io.errors import CommandError, LinkError

__all__ = ["read_limits", "place_from_home"]


async def read_limits(m) -> VehicleLimits:
    """Read the vehicle's limits and cap ``m.config.follower`` by them (see module docstring)."""
    v = m.vehicle
    names = dict(v.flavour.limit_params)
    values: dict[str, float] = {}
    for key, name in names.items():
        try:
            value = await v.read_param(name, timeout_s=0.5)
        except (CommandError, LinkError, asyncio.TimeoutError) as exc:
            m.event("vehicle", f"{name} not read ({exc}); the config's limit stands")
            continue
        if not (math.isfinite(value) and value > 0 and (key != "tilt_max_deg" or value < 90.0)):
            m.event("vehicle", f"{name} = {value!r} is not a plausible limit; ignored")
            continue
        values[key] = float(value)
    limits = VehicleLimits(**values)
    follower, notes = limit_follower(m.config.follower, limits)
    for note in notes:
        m.event("vehicle", note)
    if follower is not m.config.follower:
        m.config = dataclasses.replace(m.config, follower=follower)
    m.outcome.vehicle_limits = {
        "params": {names[k]: val for k, val in values.items()},
        "follower": {k: getattr(follower, k) for k in (
            "v_des", "approach_speed", "max_lateral_acceleration", "start_acceleration",
            "braking_deceleration", "max_tilt_deg", "max_acceleration")},
        "capped": notes,
    }
    if values:
        m.event("vehicle", "limits: " + ", ".join(f"{names[k]} {val:g}" for k, val in values.items()))
    return limits


async def place_from_home(m) -> None:
    """Place ``m.survey.pending_map`` from the vehicle's home (see module docstring)."""
    v = m.vehicle
    pending = m.survey.pending_map
    if v.backend != "pymavlink":
        raise LinkError(f"placing {pending.path.name} from the vehicle's home needs the pymavlink backend;"
                        " give --home LAT,LON[,ALT] with this one")
    watcher = HomeWatcher(lambda: None if v.pose is None else v.pose.position_ned[:2], pending.earth)
    v.add_message_listener(watcher.on_message, HOME_IDS)
    timeout = m.config.mission.home_timeout_s
    m.event("phase", f"waiting for the vehicle's home to place {pending.path.name}")
    deadline = time.monotonic() + timeout
    # HOME_POSITION is preferred: a GLOBAL_POSITION_INT-derived home is taken only after
    # half the timeout passed without one.
    while watcher.source != "HOME_POSITION":
        now = time.monotonic()
        if watcher.home is not None and now > deadline - 0.5 * timeout:
            break
        if now > deadline:
            raise LinkError(f"no home position (HOME_POSITION or GLOBAL_POSITION_INT) from the vehicle within"
                            f" {timeout:g} s: cannot place {pending.path.name}; give --home LAT,LON[,ALT]")
        if m.stopping():
            raise LinkError("stopped while waiting for the vehicle's home")
        await asyncio.sleep(0.05)
    umap, placement = pending.place(watcher.home)  # MapError (outside, too distorted): on the ground
    m.survey.place_map(umap)
    m.outcome.map_placement = placement_record(placement, watcher.source)
    m.event("map", f"placed from the vehicle's home ({watcher.source} {watcher.home.lat_deg:.7f},"
                   f" {watcher.home.lon_deg:.7f}, {watcher.home.alt_m:.1f} m): {placement.summary()}")
