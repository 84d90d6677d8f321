"""The ``fleet`` section of the companion config (issue 18)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from mavwire.typed_config import value_range as _rng

__all__ = ["FleetConfig"]


@dataclass(frozen=True)
class FleetConfig:
    """One vehicle's place in a fleet. ``vehicle_id`` 0 means no fleet (a single vehicle).

    Zenoh: ``mode`` peer (default) or client, ``listen`` / ``connect`` endpoints
    (``tcp/HOST:PORT``, ``udp/...``), multicast scouting on or off; messages are published on
    ``key_prefix/<vehicle_id>`` and read from ``key_prefix/*``.
    """

    vehicle_id: int = field(default=0, metadata=_rng(0, 65535))
    key_prefix: str = "companion/fleet"
    mode: Literal["peer", "client"] = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    publish_rate_hz: float = field(default=2.0, metadata={"range": (0.1, 50.0)})
    loss_timeout_s: float = field(default=3.0, metadata={"range": (0.2, 600.0)})
    max_segments_per_message: int = field(default=64, metadata=_rng(1, 1024))
    # One task at a time (measured: a bundle of 3 held tasks a member would not fly for a while
    # and masked them from the others; time ratio 0.427 -> 0.400 for 3 members).
    bundle_size: int = field(default=1, metadata=_rng(1, 32))
    region_tasks: bool = True  # tasks: the peaks and the flanks of wide peaks (else the peaks only)
    # Sixth pass: with peers, a member flies lanes over its target's disc instead of the jump to
    # its peak and a spiral (policy.FleetPolicy), each lane through the points whose residual is
    # at least lane_floor times the best on the disc's lanes (measured, seeds 2024, 7, 11, 13 x 4
    # maps, with the buffer below: time ratio means 3 members 0.410 -> 0.363, 5 members 0.275 ->
    # 0.263; floor 0.15 / 0.3 / 0.65 / 0.8 worse than 0.5 in the worst case).
    lane_sweep: bool = True
    lane_floor: float = field(default=0.5, metadata={"range": (0.0, 1.0)})
    claim_radius_m: float = field(default=4.0, metadata={"range": (0.1, 1000.0)})
    transit_horizon_m: float = field(default=5.0, metadata={"range": (0.0, 1000.0)})
    # Before its first move a member waits this long (fleet time) for the others' bundles, so the
    # first auction is decided with them (members that start together spread out at once).
    start_settle_s: float = field(default=1.0, metadata={"range": (0.0, 60.0)})
    min_separation_m: float = field(default=2.0, metadata={"range": (0.0, 1000.0)})
    # Planned paths keep min_separation_m + this from the others' last reported positions and
    # next waypoints (their motion between two messages).
    # (sixth pass: 0.5 -> 0.8 m; with 7 waypoints given out ahead and the lanes, 0.5 m let two
    # members pass 1.76-1.94 m apart on 4 of 24 runs; 0.8 m and the first leg checked from the
    # member's position: least 2.22 m over 32; time ratios alike)
    separation_buffer_m: float = field(default=0.8, metadata={"range": (0.0, 100.0)})
    vertical_separation_m: float = field(default=1.0, metadata={"range": (0.0, 100.0)})
    # Altitude layers: vehicle k of the fleet flies at mission.altitude_m + k * altitude_layer_m
    # (k = vehicle_id - 1).
    altitude_layer_m: float = field(default=2.0, metadata={"range": (0.0, 100.0)})
    # This member's local NED origin (its home) in the fleet's shared frame, m (north, east,
    # down): positions, segments and plans go on the wire in the shared frame.
    home_ned: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0), metadata={"range": (-1.0e5, 1.0e5)})
