"""Wind: a steady vector plus Dryden-like gusts, seeded; pure numerics (time enters as ``dt``).

Each NED axis of the gust is the first-order Dryden form (MIL-F-8785C, the longitudinal filter
``H(s) = sigma sqrt(2 L / (pi V)) / (1 + s L / V)``, used here on all three axes with their
own scale lengths ``L_u, L_v, L_w``), discretised exactly as a Gauss-Markov process:
``g[k+1] = a g[k] + sigma sqrt(1 - a^2) n[k]``, ``a = exp(-V dt / L)``, ``n ~ N(0, 1)``, so the
stationary standard deviation is ``sigma`` whatever the step.  ``V`` is the vehicle's speed
relative to the steady wind (not to the gust: a gust-dependent time constant would bias the
mean), floored at ``airspeed_min`` (a vehicle drifting with the wind still sees gusts change).
The vehicle feels the wind through its linear drag on the air-relative velocity (dynamics).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["WindModel"]


class WindModel:
    """Steady wind ``mean_ned`` (m/s) plus gusts of standard deviation ``sigma`` (m/s)."""

    def __init__(self, mean_ned=(0.0, 0.0, 0.0), sigma: float = 0.0,
                 scale_lengths_m=(200.0, 200.0, 50.0), airspeed_min: float = 1.0,
                 seed: int = 0):
        mean = np.asarray(mean_ned, dtype=float).reshape(3)
        lengths = np.asarray(scale_lengths_m, dtype=float).reshape(3)
        if not np.all(np.isfinite(mean)):
            raise ValueError(f"wind mean must be finite, got {mean_ned}")
        if not (math.isfinite(sigma) and sigma >= 0.0):
            raise ValueError(f"gust sigma must be >= 0, got {sigma}")
        if not np.all(lengths > 0.0):
            raise ValueError(f"gust scale lengths must be positive, got {scale_lengths_m}")
        if not airspeed_min > 0.0:
            raise ValueError(f"airspeed_min must be positive, got {airspeed_min}")
        self.mean = mean
        self.sigma = float(sigma)
        self.lengths = lengths
        self.airspeed_min = float(airspeed_min)
        self.rng = np.random.default_rng(seed)
        # stationary start: the first sample already has the configured spread
        self.gust = self.rng.normal(0.0, 1.0, 3) * self.sigma if self.sigma > 0.0 else np.zeros(3)

    @property
    def wind_ned(self) -> np.ndarray:
        """Current wind (m/s, NED): steady part plus gust."""
        return self.mean + self.gust

    def step(self, dt: float, vehicle_velocity_ned=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Dryden first-order gust update over ``dt`` seconds; returns the wind (m/s, NED)."""
        if self.sigma > 0.0 and dt > 0.0:
            air = np.asarray(vehicle_velocity_ned, dtype=float) - self.mean
            speed = max(self.airspeed_min, float(np.linalg.norm(air)))
            a = np.exp(-speed * dt / self.lengths)
            noise = self.rng.normal(0.0, 1.0, 3)
            self.gust = a * self.gust + self.sigma * np.sqrt(1.0 - a * a) * noise
        return self.wind_ned
