"""The vehicle's home as the autopilot reports it, and a georeferenced map placed from it.

``HomeWatcher.on_message`` takes the autopilot's messages (pymavlink objects, from
``Vehicle.add_message_listener``): ``HOME_POSITION`` (242) gives home itself;
``GLOBAL_POSITION_INT`` (33) gives where the vehicle is, which is home shifted by the local
position (``LOCAL_POSITION_NED`` is relative to home), so home is recovered by moving back by
that local offset on the frame's Earth model. ``HOME_POSITION`` wins when both are seen.

``PendingMap`` is a georeferenced map file read and checked before any socket opens (placed
once at its own centre) and placed for real in the connect phase, from the vehicle's home.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

from companion.errors import MapError
from companion.geo.frames import EarthModel, Home, LocalFrame
from companion.geo.placement import Placement

__all__ = ["HomeWatcher", "PendingMap", "HOME_IDS", "placement_record"]

_HOME_POSITION, _GPI = 242, 33
#: The message ids a ``HomeWatcher`` reads.
HOME_IDS = frozenset({_HOME_POSITION, _GPI})


class HomeWatcher:
    """The latest home seen (``home``, ``source``: "HOME_POSITION" | "GLOBAL_POSITION_INT").

    ``local_ne`` is a callable returning the vehicle's current local (north, east) metres, or
    None when no pose is known (a GLOBAL_POSITION_INT is then not used).
    """

    def __init__(self, local_ne=None, earth: EarthModel = "px4_sphere") -> None:
        self._local_ne = local_ne
        self.earth = earth
        self.home: Home | None = None
        self.source: str | None = None
        self.rejected = 0  # messages with out-of-range or non-finite fields

    def on_message(self, msg) -> None:
        mid = msg.get_msgId()
        try:
            if mid == _HOME_POSITION:
                self.home = Home.from_mavlink(msg.latitude, msg.longitude, msg.altitude)
                self.source = "HOME_POSITION"
            elif mid == _GPI and self.source != "HOME_POSITION":
                here = self._local_ne() if self._local_ne is not None else None
                if here is None:
                    return
                self.home = self._home_from_global(msg, here)
                self.source = "GLOBAL_POSITION_INT"
        except (MapError, TypeError, ValueError):
            self.rejected += 1

    def _home_from_global(self, msg, here) -> Home:
        """Home from the vehicle's own position ``msg`` and its local (north, east) ``here``."""
        now = Home.from_mavlink(msg.lat, msg.lon, msg.alt)
        n, e = float(here[0]), float(here[1])
        if not (math.isfinite(n) and math.isfinite(e)):
            raise ValueError("local position not finite")
        if math.hypot(n, e) < 1e-3:
            return Home(now.lat_deg, now.lon_deg, (msg.alt - msg.relative_alt) * 1e-3)
        lat, lon = LocalFrame(now, self.earth).ne_to_geodetic([[-n, -e]])
        return Home(float(lat[0]), float(lon[0]), (msg.alt - msg.relative_alt) * 1e-3)


def placement_record(placement: Placement, source: str) -> dict:
    """``placement`` as plain JSON values for ``report.json`` (``source``: where home came from)."""
    rec = asdict(placement)
    rec["home"] = {"lat_deg": placement.home.lat_deg, "lon_deg": placement.home.lon_deg,
                   "alt_m": placement.home.alt_m, "source": source}
    rec["local_bounds"] = list(placement.local_bounds)
    rec["source_bounds"] = list(placement.source_bounds)
    return rec


@dataclass(frozen=True)
class PendingMap:
    """A georeferenced map file to be placed once the vehicle's home is known."""

    path: Path
    require_home_inside: bool = True
    earth: EarthModel = "px4_sphere"

    def check(self):
        """Read and check the file now (placed at its own centre); ``MapError`` if refused.
        Returns the provisional ``Placement``."""
        from companion.geo.loader import load_georeferenced

        probe = Home(0.0, 0.0)  # far away: only the map's extent is wanted from this one
        _, first = load_georeferenced(self.path, probe, require_home_inside=False, earth=self.earth,
                                      max_projection_error_m=1e12)
        b = first.local_bounds
        centre = LocalFrame(probe, self.earth).ne_to_geodetic([[0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])]])
        home = Home(float(centre[0][0]), float(centre[1][0]))
        _, placement = load_georeferenced(self.path, home, require_home_inside=False, earth=self.earth)
        return placement

    def place(self, home: Home):
        """``(umap, Placement)`` in ``home``'s local NED frame (``MapError`` if refused)."""
        from companion.geo.loader import load_georeferenced

        return load_georeferenced(self.path, home, require_home_inside=self.require_home_inside,
                                  earth=self.earth)
