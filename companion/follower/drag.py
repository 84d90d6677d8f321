"""In-flight estimate of the linear drag per unit mass (our addition; SPEC §8 models none).

The double integrator of eq. 3.38 has no drag, but a multicopter has (PX4 SIH: 1 N/(m/s) on
1 kg). Unmodelled, it makes the vehicle lag the target by ``k v / Kp`` on every curve (the
integral term cannot follow a velocity that turns). ``DragEstimator`` learns ``k`` (1/s) in

    a_measured - a_commanded_and_realized = -k v        (horizontal axes)

with a Kalman filter (random walk), so the law can feed ``+k v_ref`` forward. In a steady wind
``W`` the drag acts on the air-relative velocity, ``-k (v - W) = -k v + b``: the residual holds
a constant bias ``b = k W`` that a fit of ``k`` alone reads as a drag changing with the heading
(upwind more, downwind less, by ``k |W| / |v|``: 1.2 m/s of wind at 1 m/s made it swing by
+-120 % and the tracking miss 0.05 m, ``companion bench world``). So the filter has the bias as
two more states, fed forward by the compensated law like ``k v_ref`` (our choice), held while
the hand-over blend sends the autopilot's command (``learn_bias``).
"""

from __future__ import annotations

import math

__all__ = ["DragEstimator"]


class DragEstimator:
    """Kalman filter on the linear drag coefficient per unit mass ``k`` (1/s) and the
    residual's constant north/east bias ``bias`` (m/s^2: the wind's drag ``k W``).

    ``process_noise`` (1/s per sqrt(s)) lets ``k`` drift, ``bias_process_noise`` (m/s^2 per
    sqrt(s)) the bias; ``bias_std`` is the bias's initial spread (0: the one-state filter on
    ``k`` alone); ``accel_noise`` (m/s^2) is the noise of the acceleration residual;
    innovations beyond ``gate`` sigmas are applied with a correspondingly smaller gain. ``k``
    is clamped to ``[0, k_max]``.
    """

    def __init__(
        self,
        initial: float = 0.0,
        initial_std: float = 0.5,
        process_noise: float = 0.05,
        accel_noise: float = 0.5,
        k_max: float = 3.0,
        gate: float = 3.0,
        bias_std: float = 0.05,
        bias_process_noise: float = 0.05,
    ) -> None:
        for name, v in (
            ("initial", initial),
            ("initial_std", initial_std),
            ("process_noise", process_noise),
            ("accel_noise", accel_noise),
            ("k_max", k_max),
            ("bias_std", bias_std),
            ("bias_process_noise", bias_process_noise),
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
        self.bias_std, self.bias_process_noise = bias_std, bias_process_noise
        self.reset()

    def reset(self) -> None:
        """Back to the initial value and spread (bias zero)."""
        self.k, std = self._initial
        self.bias = [0.0, 0.0]
        self.learn_bias = True  # False: the bias is held (the follower's hand-over blend)
        b2 = self.bias_std * self.bias_std
        self._p = [[std * std, 0.0, 0.0], [0.0, b2, 0.0], [0.0, 0.0, b2]]  # of (k, b_n, b_e)

    @property
    def variance(self) -> float:
        """Variance of ``k``."""
        return self._p[0][0]

    def update(self, dt: float, velocity, residual) -> float:
        """One step with the horizontal ``velocity`` (m/s) and acceleration ``residual``
        (measured minus expected, m/s^2); returns the new ``k``."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt: expected a finite number >= 0, got {dt!r}")
        p = self._p
        p[0][0] = min(p[0][0] + self.process_noise**2 * dt, 1e2)
        if self.bias_std > 0.0 and self.learn_bias:
            for i in (1, 2):
                p[i][i] = min(p[i][i] + self.bias_process_noise**2 * dt, 1e2)
        r2 = self.accel_noise * self.accel_noise
        x = [self.k, self.bias[0], self.bias[1]]
        learn = self.learn_bias and self.bias_std > 0.0  # else the bias is held
        for axis in range(2):
            v = -float(velocity[axis])
            y = float(residual[axis])
            if not (math.isfinite(v) and math.isfinite(y)):
                raise ValueError("drag estimator input: not finite")
            # measurement y = v k + b_axis: H = (v, 1 on this axis's bias b, 0 on the other's c)
            b = 1 + axis
            innov = y - (v * x[0] + x[b])
            if learn:  # P H over (k, b, c); c's row is P[c][0] v + P[c][b]
                ph = [p[0][0] * v + p[0][b], 0.0, 0.0]
                ph[1] = p[1][0] * v + p[1][b]
                ph[2] = p[2][0] * v + p[2][b]
                idx = (0, 1, 2)
                sv = v * ph[0] + ph[b] + r2
            else:
                ph = [p[0][0] * v, 0.0, 0.0]
                idx = (0,)
                sv = v * ph[0] + r2
            ratio = abs(innov) / math.sqrt(sv)
            scale = self.gate / ratio if ratio > self.gate else 1.0
            for i in idx:
                g = scale * (ph[i] / sv)
                x[i] += g * innov
                row = p[i]
                for j in idx:
                    row[j] -= g * ph[j]
            p[0][0] = max(p[0][0], 1e-12)
        self.k = min(max(x[0], 0.0), self.k_max)
        self.bias = [x[1], x[2]]
        return self.k
