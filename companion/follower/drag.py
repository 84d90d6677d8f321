"""In-flight estimate of the linear drag per unit mass (our addition; SPEC §8 models none).

The double integrator of eq. 3.38 has no drag, but a multicopter has (PX4 SIH: 1 N/(m/s) on
1 kg). Unmodelled, it makes the vehicle lag the target by ``k v / Kp`` on every curve (the
integral term cannot follow a velocity that turns). ``DragEstimator`` learns ``k`` (1/s) in

    a_measured - a_commanded_and_realized = -k v        (horizontal axes)

with a one-state Kalman filter (random walk), so the law can feed ``+k v_ref`` forward.
"""

from __future__ import annotations

import math

__all__ = ["DragEstimator"]


class DragEstimator:
    """One-state Kalman filter on the linear drag coefficient per unit mass ``k`` (1/s).

    ``process_noise`` (1/s per sqrt(s)) lets ``k`` drift; ``accel_noise`` (m/s^2) is the noise
    of the acceleration residual; innovations beyond ``gate`` sigmas are applied with a
    correspondingly smaller gain. ``k`` is clamped to ``[0, k_max]``.
    """

    def __init__(
        self,
        initial: float = 0.0,
        initial_std: float = 0.5,
        process_noise: float = 0.05,
        accel_noise: float = 0.5,
        k_max: float = 3.0,
        gate: float = 3.0,
    ) -> None:
        for name, v in (
            ("initial", initial),
            ("initial_std", initial_std),
            ("process_noise", process_noise),
            ("accel_noise", accel_noise),
            ("k_max", k_max),
        ):
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"drag estimator {name}: expected a finite number >= 0, got {v!r}")
        if accel_noise <= 0.0:
            raise ValueError("drag estimator accel_noise: must be > 0")
        self.k_max = k_max
        self.process_noise = process_noise
        self.accel_noise = accel_noise
        self.gate = gate
        self._initial = (min(initial, k_max), initial_std)
        self.reset()

    def reset(self) -> None:
        """Back to the initial value and spread."""
        self.k, std = self._initial
        self.variance = std * std

    def update(self, dt: float, velocity, residual) -> float:
        """One step with the horizontal ``velocity`` (m/s) and acceleration ``residual``
        (measured minus expected, m/s^2); returns the new ``k``."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt: expected a finite number >= 0, got {dt!r}")
        self.variance = min(self.variance + self.process_noise**2 * dt, 1e2)
        r2 = self.accel_noise * self.accel_noise
        k, p = self.k, self.variance
        for axis in range(2):
            h = -float(velocity[axis])
            y = float(residual[axis])
            if not (math.isfinite(h) and math.isfinite(y)):
                raise ValueError("drag estimator input: not finite")
            s = h * h * p + r2
            innov = y - h * k
            gain = p * h / s
            ratio = abs(innov) / math.sqrt(s)
            if ratio > self.gate:
                gain *= self.gate / ratio
            k += gain * innov
            p = max((1.0 - gain * h) * p, 1e-12)
        self.k = min(max(k, 0.0), self.k_max)
        self.variance = p
        return self.k
