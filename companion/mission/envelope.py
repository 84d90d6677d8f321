"""The flight envelope (SPEC §9, issue 11): where the vehicle may be, checked every tick.

Pure: positions in, a breach or None out. Four limits, each a failsafe kind:

* ``envelope_vertical``   |down - target down| beyond ``vertical_m`` (the path: the
  follower's target position, at the waypoints' planned altitude);
* ``envelope_horizontal`` horizontal distance to the target beyond ``horizontal_m``;
* ``geofence``            outside the map bounds grown by ``geofence_margin_m``;
* ``ceiling``             higher than the mission altitude plus ``ceiling_margin_m`` (raised
  with the highest waypoint planned: ``raise_ceiling``, the altitude per peak of issue 15);
* ``separation``          (a fleet, issue 18) another member closer than its
  ``min_separation_m`` horizontally and ``vertical_m`` vertically (``separation``: a declared
  ``companion.fleet.separation.SeparationSource``).

The path limits are armed (``arm()``) only once the follower's hand-over blend is done and it
has converged once; geofence and ceiling hold from the hand-over on.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["Envelope", "Breach"]


class Breach(NamedTuple):
    kind: str  # envelope_vertical | envelope_horizontal | geofence | ceiling
    detail: str


class Envelope:
    """Limits of one flight; ``bounds`` (north_min, north_max, east_min, east_max) or None."""

    def __init__(self, *, vertical_m: float, horizontal_m: float, ceiling_down_m: float,
                 bounds=None, geofence_margin_m: float = 0.0, separation=None) -> None:
        self.vertical_m = float(vertical_m)
        self.horizontal_m = float(horizontal_m)
        self.ceiling_down_m = float(ceiling_down_m)  # NED down of the ceiling (negative)
        self.fence = None
        if bounds is not None:
            m = float(geofence_margin_m)
            b = [float(x) for x in bounds]
            self.fence = (b[0] - m, b[1] + m, b[2] - m, b[3] + m)
        self.path_armed = False
        self.separation = separation

    def raise_ceiling(self, ceiling_down_m: float) -> None:
        """Issue 15 (altitude per peak): the ceiling follows the planned path up, never down
        (the vehicle may still be above a lower waypoint appended ahead)."""
        self.ceiling_down_m = min(self.ceiling_down_m, float(ceiling_down_m))

    def arm(self) -> None:
        """From now on the path limits (vertical, horizontal) count too."""
        self.path_armed = True

    def check(self, position_ned, target_ned) -> Breach | None:
        """The first limit ``position_ned`` breaks (vs. the path point ``target_ned``)."""
        n, e, d = float(position_ned[0]), float(position_ned[1]), float(position_ned[2])
        if d < self.ceiling_down_m:
            return Breach("ceiling", f"altitude {-d:.2f} m above the ceiling {-self.ceiling_down_m:.2f} m")
        f = self.fence
        if f is not None and not (f[0] <= n <= f[1] and f[2] <= e <= f[3]):
            return Breach("geofence", f"position N {n:.2f} E {e:.2f} outside the geofence "
                                      f"N [{f[0]:g}, {f[1]:g}] E [{f[2]:g}, {f[3]:g}]")
        sep = self.separation
        if sep is not None:
            near = sep.nearest((n, e, d))
            if near is not None and near[0] < sep.min_separation_m and near[1] < sep.vertical_separation_m:
                return Breach("separation", f"member {near[2]} {near[0]:.2f} m away horizontally, {near[1]:.2f} m "
                                            f"vertically (limits {sep.min_separation_m:g} m, {sep.vertical_separation_m:g} m)")
        if not self.path_armed or target_ned is None:
            return None
        dv = abs(d - float(target_ned[2]))
        if dv > self.vertical_m:
            return Breach("envelope_vertical", f"{dv:.2f} m off the path vertically (limit {self.vertical_m:g} m)")
        dh = math.hypot(n - float(target_ned[0]), e - float(target_ned[1]))
        if dh > self.horizontal_m:
            return Breach("envelope_horizontal", f"{dh:.2f} m off the path horizontally (limit {self.horizontal_m:g} m)")
        return None
