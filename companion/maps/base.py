"""What every uncertainty map offers (positions are (north, east) metres of local NED)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from companion.errors import MapError

__all__ = ["Bounds", "UncertaintyMap", "as_points", "check_bounds"]

Bounds = tuple[float, float, float, float]  # north_min, north_max, east_min, east_max


@runtime_checkable
class UncertaintyMap(Protocol):
    """What the planner needs of a map; positions are (north, east) in metres."""

    bounds: Bounds

    def value(self, xy) -> np.ndarray: ...

    def gradient(self, xy) -> np.ndarray: ...

    def second_differences(self, xy, dx: float | None = None) -> np.ndarray: ...


def as_points(xy) -> np.ndarray:
    pts = np.asarray(xy, dtype=float)
    if pts.shape[-1:] != (2,):
        raise ValueError(f"points must have a last axis of length 2, got shape {pts.shape}")
    return pts


def check_bounds(bounds, what: str = "map") -> Bounds:
    try:
        b = tuple(float(v) for v in bounds)
    except (TypeError, ValueError) as exc:
        raise MapError(f"{what}: bounds must be 4 numbers [north_min, north_max, east_min, east_max]") from exc
    if len(b) != 4 or not all(np.isfinite(b)):
        raise MapError(f"{what}: bounds must be 4 finite numbers [north_min, north_max, east_min, east_max]")
    if not (b[0] < b[1] and b[2] < b[3]):
        raise MapError(f"{what}: bounds {list(b)} are empty (need north_min < north_max, east_min < east_max)")
    return b  # type: ignore[return-value]


