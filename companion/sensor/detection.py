"""The detection probability of a look: falls with range, incidence and ground speed (issue 15).

Pure numerics. **choice** (the issue asks for the shape, not a formula):

    p = p_max * 1 / (1 + (R / R_half)^2) * cos(theta)^k * s(v)

``R`` the slant range (m) from the sensor to the ground point, ``R_half`` the range at which
the range factor is one half (a target's size in pixels falls like 1/R); ``theta`` the
incidence angle of the ray on the (flat, level) ground, measured from the vertical;
``s(v) = clip(2 - v / v_max, 0, 1)``: full up to the maximum useful speed ``v_max`` (motion
blur below a pixel), falling linearly to 0 at twice it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Detection"]


@dataclass(frozen=True)
class Detection:
    """Detection probability model (module docstring); ``half_range_m = inf`` switches the
    range factor off, ``incidence_exponent = 0`` the incidence factor."""

    p_max: float = 1.0
    half_range_m: float = math.inf
    incidence_exponent: float = 0.0
    max_useful_speed: float = math.inf

    def __post_init__(self):
        if not (0.0 < self.p_max <= 1.0):
            raise ValueError(f"detection p_max must be in (0, 1], got {self.p_max!r}")
        if not self.half_range_m > 0:
            raise ValueError(f"detection half_range_m must be > 0, got {self.half_range_m!r}")
        if not (math.isfinite(self.incidence_exponent) and self.incidence_exponent >= 0):
            raise ValueError(f"detection incidence_exponent must be >= 0, got {self.incidence_exponent!r}")
        if not self.max_useful_speed > 0:
            raise ValueError(f"detection max_useful_speed must be > 0, got {self.max_useful_speed!r}")

    def speed_factor(self, speed) -> np.ndarray:
        """``s(v)``: 1 up to ``max_useful_speed``, linearly to 0 at twice it."""
        v = np.abs(np.asarray(speed, dtype=float))
        return np.clip(2.0 - v / self.max_useful_speed, 0.0, 1.0)

    def probability(self, slant_range, incidence, speed=0.0) -> np.ndarray:
        """``p`` (module docstring) for slant ranges (m), incidence angles (rad from the
        vertical) and ground speeds (m/s), broadcast together."""
        R = np.asarray(slant_range, dtype=float)
        th = np.asarray(incidence, dtype=float)
        p = np.full(np.broadcast(R, th).shape, self.p_max)
        if math.isfinite(self.half_range_m):
            p = p / (1.0 + (R / self.half_range_m) ** 2)
        if self.incidence_exponent > 0:
            p = p * np.clip(np.cos(th), 0.0, 1.0) ** self.incidence_exponent
        return p * self.speed_factor(speed)
