"""A model of the inner loop as the outer loop sees it: a delay, then a first-order lag.

SPEC §7–8 do not model the autopilot's attitude and thrust loops. The lag-compensated law
(our choice, ``FollowerConfig.law = "compensated"``) needs an estimate of the acceleration the
vehicle is *actually* realizing and of where the vehicle will be when a command sent now takes
effect. This model supplies both: each channel ``x`` follows ``tau x' = u(t - delay) - x`` with
the commands held between ticks (zero-order hold), integrated exactly.

Channels 0–2 are the NED acceleration (m/s^2); channel 3 is the vertical part of the
normalized thrust (for the hover-thrust estimator). Pure float arithmetic, no clock: time is
the sum of the ``dt`` given to ``advance``.
"""

from __future__ import annotations

import math
from collections import deque

__all__ = ["InnerLoopModel"]


def _lag_factor(h: float, tau: float) -> float:
    return 1.0 if tau <= 0.0 else 1.0 - math.exp(-h / tau)


class InnerLoopModel:
    """Delay + first-order lag per channel; ``taus`` has 4 entries (x, y, z accel, thrust)."""

    def __init__(self, taus=(0.1, 0.1, 0.05, 0.05), delay: float = 0.02, initial=None) -> None:
        taus = tuple(float(t) for t in taus)
        if len(taus) != 4 or not all(math.isfinite(t) and t >= 0.0 for t in taus):
            raise ValueError(f"taus: expected 4 finite time constants >= 0, got {taus!r}")
        if not (math.isfinite(delay) and delay >= 0.0):
            raise ValueError(f"delay: must be a finite number >= 0, got {delay!r}")
        self.taus = taus
        self.delay = float(delay)
        self.reset(initial)

    def reset(self, initial=None) -> None:
        """Forget the pending commands; every channel at ``initial`` (default zeros)."""
        x = [0.0, 0.0, 0.0, 0.0] if initial is None else [float(v) for v in initial]
        self.t = 0.0
        self.state = list(x)  # realized values now
        self.active = list(x)  # command acting now
        self._queue: deque = deque()  # (apply_time, values) in time order
        self._fh, self._ftaus, self._f = None, None, None  # lag factors of the last step

    def push(self, values) -> None:
        """A command sent now; it acts from ``now + delay``."""
        self._queue.append((self.t + self.delay, tuple(float(v) for v in values)))
        if self.delay <= 0.0:
            self._pop_due(self.t)

    def _pop_due(self, t: float) -> None:
        q = self._queue
        while q and q[0][0] <= t + 1e-9:
            self.active = list(q.popleft()[1])

    def advance(self, dt: float) -> None:
        """Propagate the realized values by ``dt`` seconds (exact for held commands)."""
        t_end = self.t + dt
        x, taus = self.state, self.taus
        self._pop_due(self.t)
        t = self.t
        while True:
            nxt = self._queue[0][0] if self._queue else math.inf
            t_stop = min(nxt, t_end)
            h = t_stop - t
            if h > 0.0:
                u = self.active
                if h != self._fh or taus is not self._ftaus:  # one tick is usually one step
                    self._fh, self._ftaus = h, taus
                    self._f = [_lag_factor(h, tau) for tau in taus]
                f = self._f
                x[0] += (u[0] - x[0]) * f[0]
                x[1] += (u[1] - x[1]) * f[1]
                x[2] += (u[2] - x[2]) * f[2]
                x[3] += (u[3] - x[3]) * f[3]
                t = t_stop
            if nxt <= t_end + 1e-9:
                self._pop_due(nxt)
                t = max(t, nxt)
                if nxt >= t_end - 1e-9:
                    break
            else:
                break
        self.t = t_end

    def predict(self, position, velocity, horizon: float):
        """Position, velocity and acceleration ``horizon`` s ahead from the measured state.

        Uses the realized acceleration of the model and the commands already sent; commands
        not yet sent are assumed to repeat the last one. Returns three 3-tuples.
        """
        p = [float(position[0]), float(position[1]), float(position[2])]
        v = [float(velocity[0]), float(velocity[1]), float(velocity[2])]
        a = self.state[:3]
        u = self.active[:3]
        t = self.t
        t_end = t + horizon
        pending = iter(self._queue)
        nxt = next(pending, None)
        taus = self.taus
        while t < t_end - 1e-12:
            t_stop = t_end if nxt is None else min(nxt[0], t_end)
            h = t_stop - t
            if h > 0.0:
                for k in range(3):
                    tau = taus[k]
                    d = a[k] - u[k]
                    if tau > 0.0:
                        e = math.exp(-h / tau)
                        one_e = tau * (1.0 - e)
                        p[k] += v[k] * h + 0.5 * u[k] * h * h + d * tau * (h - one_e)
                        v[k] += u[k] * h + d * one_e
                        a[k] = u[k] + d * e
                    else:
                        p[k] += v[k] * h + 0.5 * u[k] * h * h
                        v[k] += u[k] * h
                        a[k] = u[k]
                t = t_stop
            if nxt is not None and nxt[0] <= t + 1e-9:
                u = list(nxt[1][:3])
                nxt = next(pending, None)
        return (p[0], p[1], p[2]), (v[0], v[1], v[2]), (a[0], a[1], a[2])
