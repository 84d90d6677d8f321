"""A point-mass vehicle with a lagging inner loop: the test and benchmark model (issue 3).

NOT a flight model and not used in flight: the closed-loop tests and ``companion bench
follower`` fly the follower on it without MAVLink. The vehicle is a point mass (NED) pushed
by gravity and a thrust vector ``-T b3`` whose direction ``b3`` (the body z axis) and magnitude
``T`` follow the commanded ones through first-order lags (default 0.1 s and 0.05 s), after a
command delay (default 20 ms). The commanded ``T`` comes from the normalized thrust through the
linear thrust model with the vehicle's *true* hover thrust, which may differ from the one the
follower assumes. Optional linear drag. Integration: ``substeps`` exact-lag steps per ``step``.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from companion.follower.attitude import GRAVITY

__all__ = ["LaggedPointMass", "body_z_from_quaternion"]


def body_z_from_quaternion(q) -> tuple[float, float, float]:
    """Third column of the rotation matrix of the unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


class LaggedPointMass:
    """Point mass whose thrust direction and magnitude lag the command (test/benchmark model).

    ``command(quaternion, thrust)`` sets the attitude and normalized thrust sent at the
    current time; ``step(dt)`` advances the simulation. ``position``, ``velocity`` and
    ``acceleration`` (NED numpy arrays) are the true state.
    """

    def __init__(
        self,
        position=(0.0, 0.0, -1.0),
        velocity=(0.0, 0.0, 0.0),
        mass: float = 1.0,
        hover_thrust: float = 0.49,
        tau_direction: float = 0.1,
        tau_thrust: float = 0.05,
        delay: float = 0.02,
        drag: float = 0.0,
        substeps: int = 4,
        wind_ned=(0.0, 0.0, 0.0),
        g: float = GRAVITY,
    ) -> None:
        self.position = np.array(position, dtype=float)
        self.velocity = np.array(velocity, dtype=float)
        self.mass, self.hover_thrust, self.g = float(mass), float(hover_thrust), float(g)
        self.tau_direction, self.tau_thrust = float(tau_direction), float(tau_thrust)
        self.delay, self.drag, self.substeps = float(delay), float(drag), int(substeps)
        self.wind = np.array(wind_ned, dtype=float)  # the drag acts on the air-relative velocity
        self.t = 0.0
        self.b3 = np.array([0.0, 0.0, 1.0])  # body z (down) axis in NED: level
        self.T = self.mass * self.g  # hovering
        self._b3_cmd = self.b3.copy()
        self._T_cmd = self.T
        self._queue: deque = deque()
        self.acceleration = np.zeros(3)

    def command(self, quaternion, thrust: float) -> None:
        """Attitude ``(w, x, y, z)`` and normalized thrust sent now; they act after ``delay``."""
        b3 = np.array(body_z_from_quaternion(quaternion))
        b3 /= np.linalg.norm(b3)
        t_cmd = float(thrust) / self.hover_thrust * self.mass * self.g
        self._queue.append((self.t + self.delay, b3, t_cmd))

    def step(self, dt: float) -> None:
        """Advance by ``dt`` seconds."""
        h = dt / self.substeps
        kd = 1.0 - math.exp(-h / self.tau_direction) if self.tau_direction > 0 else 1.0
        kt = 1.0 - math.exp(-h / self.tau_thrust) if self.tau_thrust > 0 else 1.0
        for _ in range(self.substeps):
            while self._queue and self._queue[0][0] <= self.t + 1e-9:
                _, self._b3_cmd, self._T_cmd = self._queue.popleft()
            self.b3 = self.b3 + kd * (self._b3_cmd - self.b3)
            self.b3 /= np.linalg.norm(self.b3)
            self.T += kt * (self._T_cmd - self.T)
            a = -(self.T / self.mass) * self.b3
            a[2] += self.g
            a -= (self.drag / self.mass) * (self.velocity - self.wind)
            self.position += self.velocity * h + 0.5 * a * h * h
            self.velocity += a * h
            self.acceleration = a
            self.t += h
