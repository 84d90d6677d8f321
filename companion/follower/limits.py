"""The vehicle's own limits (read from the autopilot) applied to the follower's settings.

``VehicleLimits`` holds what the autopilot allows (PX4: ``MPC_XY_VEL_MAX``, ``MPC_ACC_HOR``,
``MPC_TILTMAX_AIR``, ``MPC_Z_VEL_MAX_UP`` / ``_DN``); ``limit_follower`` lowers every follower
setting that asks more than that and says which (the config's value is the wish, the vehicle's
the bound: DESIGN "never trust the airframe"). Pure.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

__all__ = ["VehicleLimits", "limit_follower", "G"]

G = 9.80665


@dataclass(frozen=True)
class VehicleLimits:
    """The vehicle's limits; ``None`` for one the autopilot did not give (speeds m/s, m/s^2,
    degrees)."""

    xy_speed_max: float | None = None
    horizontal_acceleration: float | None = None
    tilt_max_deg: float | None = None
    up_speed_max: float | None = None
    down_speed_max: float | None = None

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"vehicle limit {f.name} must be a positive number, got {v!r}")
        if self.tilt_max_deg is not None and self.tilt_max_deg >= 90.0:
            raise ValueError(f"vehicle limit tilt_max_deg must be below 90, got {self.tilt_max_deg!r}")

    def lateral_acceleration_max(self) -> float | None:
        """The horizontal acceleration the vehicle allows: ``MPC_ACC_HOR``, at most what the
        tilt limit gives in level flight (``g tan(tilt)``); None if neither is known."""
        cands = [self.horizontal_acceleration]
        if self.tilt_max_deg is not None:
            cands.append(G * math.tan(math.radians(self.tilt_max_deg)))
        cands = [c for c in cands if c is not None]
        return min(cands) if cands else None


def limit_follower(cfg, limits: VehicleLimits):
    """``(cfg', notes)``: the follower config ``cfg`` with every setting above the vehicle's
    limit lowered to it, and one note per lowered setting ("key wanted X, vehicle allows Y").

    ``v_des`` is capped by the horizontal speed limit, ``approach_speed`` (the closing speed
    back to the path, any direction) by it and by the vertical ones; the speed
    profile's lateral, start and braking accelerations by ``MPC_ACC_HOR`` (and the tilt);
    ``max_tilt_deg`` by the tilt limit; ``max_acceleration`` (the path law's command) by the
    acceleration the tilt limit gives. A limit switched off in the config (0: the thesis's
    plain law) stays off."""
    changes: dict[str, float] = {}
    notes: list[str] = []

    def cap(key: str, bound: float | None, what: str) -> None:
        if bound is None:
            return
        value = changes.get(key, getattr(cfg, key))
        if value > bound:
            changes[key] = float(bound)
            notes.append(f"follower.{key} {value:.3g} is above the vehicle's {what} {bound:.3g}: capped")

    cap("v_des", limits.xy_speed_max, "horizontal speed limit")
    cap("approach_speed", limits.xy_speed_max, "horizontal speed limit")
    vertical = [x for x in (limits.up_speed_max, limits.down_speed_max) if x is not None]
    cap("approach_speed", min(vertical) if vertical else None, "vertical speed limit")
    lateral = limits.lateral_acceleration_max()
    cap("max_lateral_acceleration", lateral, "horizontal acceleration limit")
    cap("start_acceleration", limits.horizontal_acceleration, "horizontal acceleration limit")
    cap("braking_deceleration", limits.horizontal_acceleration, "horizontal acceleration limit")
    if limits.tilt_max_deg is not None:
        cap("max_tilt_deg", limits.tilt_max_deg, "tilt limit")
        cap("max_acceleration", G * math.tan(math.radians(limits.tilt_max_deg)), "tilt-limited acceleration")
    return (dataclasses.replace(cfg, **changes) if changes else cfg), notes
