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
        if len(values) == 4:  # the tick's case, without a generator (hot path)
            vals = (float(values[0]), float(values[1]), float(values[2]), float(values[3]))
        else:
            vals = tuple(float(v) for v in values)
        self._queue.append((self.t + self.delay, vals))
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
                    f0 = _lag_factor(h, taus[0])
                    f1 = f0 if taus[1] == taus[0] else _lag_factor(h, taus[1])
                    f2 = f1 if taus[2] == taus[1] else _lag_factor(h, taus[2])
                    f3 = f2 if taus[3] == taus[2] else _lag_factor(h, taus[3])
                    self._f = [f0, f1, f2, f3]  # equal taus share one exp (hot path)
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
        t = self.t
        t_end = t + horizon
        taus = self.taus
        if not self._queue and t < t_end - 1e-12 and taus[0] > 0.0 and taus[1] > 0.0 and taus[2] > 0.0:
            return self._predict_one_step(position, velocity, t_end - t)
        p = [float(position[0]), float(position[1]), float(position[2])]
        v = [float(velocity[0]), float(velocity[1]), float(velocity[2])]
        a = self.state[:3]
        u = self.active[:3]
        pending = iter(self._queue)
        nxt = next(pending, None)
        while t < t_end - 1e-12:
            t_stop = t_end if nxt is None else min(nxt[0], t_end)
            h = t_stop - t
            if h > 0.0:
                e_prev, tau_prev = None, None  # x and y share their tau: one exp for both
                for k in range(3):
                    tau = taus[k]
                    d = a[k] - u[k]
                    uk = u[k]
                    if tau > 0.0:
                        if tau != tau_prev:
                            e_prev, tau_prev = math.exp(-h / tau), tau
                        e = e_prev
                        one_e = tau * (1.0 - e)
                        p[k] += v[k] * h + 0.5 * uk * h * h + d * tau * (h - one_e)
                        v[k] += uk * h + d * one_e
                        a[k] = uk + d * e
                    else:
                        p[k] += v[k] * h + 0.5 * uk * h * h
                        v[k] += uk * h
                        a[k] = uk
                t = t_stop
            if nxt is not None and nxt[0] <= t + 1e-9:
                u = list(nxt[1][:3])
                nxt = next(pending, None)
        return (p[0], p[1], p[2]), (v[0], v[1], v[2]), (a[0], a[1], a[2])

    def _predict_one_step(self, position, velocity, h: float):
        """``predict`` when no command is pending and every lag is > 0: one step of ``h``
        seconds, the loop's arithmetic written out per axis (hot path, issue 13)."""
        ta, tb, tc = self.taus[0], self.taus[1], self.taus[2]
        x, act = self.state, self.active
        ea = math.exp(-h / ta)
        eb = ea if tb == ta else math.exp(-h / tb)
        ec = eb if tc == tb else math.exp(-h / tc)
        p0, p1, p2 = float(position[0]), float(position[1]), float(position[2])
        v0, v1, v2 = float(velocity[0]), float(velocity[1]), float(velocity[2])
        u0, u1, u2 = act[0], act[1], act[2]
        d0, d1, d2 = x[0] - u0, x[1] - u1, x[2] - u2
        o0, o1, o2 = ta * (1.0 - ea), tb * (1.0 - eb), tc * (1.0 - ec)
        return (
            (
                p0 + (v0 * h + 0.5 * u0 * h * h + d0 * ta * (h - o0)),
                p1 + (v1 * h + 0.5 * u1 * h * h + d1 * tb * (h - o1)),
                p2 + (v2 * h + 0.5 * u2 * h * h + d2 * tc * (h - o2)),
            ),
            (v0 + (u0 * h + d0 * o0), v1 + (u1 * h + d1 * o1), v2 + (u2 * h + d2 * o2)),
            (u0 + d0 * ea, u1 + d1 * eb, u2 + d2 * ec),
        )
