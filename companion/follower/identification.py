"""In-flight identification of the inner loop (issue 11 item 4; our addition, SPEC §7 leaves the
inner loop out): the time constants and the delay that ``InnerLoopModel`` otherwise takes from
``FollowerConfig`` (``inner_loop_tau_s``, ``thrust_tau_s``, ``command_delay_s``).

Model (the one ``InnerLoopModel`` assumes): each acceleration channel ``f`` follows
``tau f' = u(t - delay) - f``; the vehicle measures ``a = f - k v`` (``k`` the linear drag per
unit mass, learned by ``DragEstimator`` and passed in). Sampled at the ticks, with ``F_k`` the
mean of ``f`` over tick ``k`` (from the velocity difference) and ``U_k`` the mean of the
commands over the same tick shifted by ``delay + dt/2``::

    F_k - U_k = alpha (F_{k-1} - U_k),   alpha = exp(-dt / tau)

a regression with one unknown. For each candidate delay of a small bank (0-60 ms), a scalar
recursive least squares with directional forgetting estimates ``alpha`` for the horizontal
channel (the attitude lag; taken across the velocity, where drag has no part, above 0.2 m/s)
and for the vertical one (the thrust lag), and scores its one-step prediction errors; the
horizontal score picks the delay. The attitude lag and the delay are confident once the
spread of the attitude time constant is small (relative standard deviation below
``confident_rel_std``) over at least ``min_samples`` excited samples; the thrust lag
separately, on the vertical channel's own spread (level flight seldom excites it). Once
confident, the bank is updated on every ``thin``-th tick only (cost). Measured choice: on the
lagged point mass a bank of first-order models tracked tau within 30 % in 2-5 s of flight.
Pure float arithmetic; time enters as the pose times.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

__all__ = ["InnerLoopIdentifier", "Identified", "DELAYS_S"]

DELAYS_S = (0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06)
TAU_RANGE_S = (0.02, 0.5)


class Identified(NamedTuple):
    """The best model so far: time constants and delay (s), and how sure it is."""

    tau_attitude: float
    tau_thrust: float
    delay: float
    confident: bool  # tau_attitude and delay
    thrust_confident: bool  # tau_thrust (the vertical channel is seldom excited in level flight)
    rel_std: float  # relative standard deviation of tau_attitude
    rel_std_thrust: float
    score_ratio: float  # best delay's score / the second best's (lower: clearer)


class _Scalar:
    """Scalar RLS ``y = alpha x`` with directional forgetting and a prediction-error score."""

    __slots__ = ("num", "den", "score", "n")

    def __init__(self) -> None:
        self.num = 0.0
        self.den = 0.0
        self.score = 0.0
        self.n = 0

    def update(self, x: float, y: float, lam: float, min_x2: float) -> float:
        a = self.num / self.den if self.den > 0.0 else 0.9
        e = y - a * x
        x2 = x * x
        if x2 > min_x2:  # forget only along excited directions
            self.num *= lam
            self.den *= lam
            self.score *= lam
            self.n += 1
        self.num += x * y
        self.den += x2
        self.score += e * e
        return e


def _tau(alpha: float, dt: float) -> float:
    lo, hi = TAU_RANGE_S
    if not alpha > 0.0:
        return lo
    if alpha >= 1.0:
        return hi
    return min(max(-dt / math.log(alpha), lo), hi)


class InnerLoopIdentifier:
    """Feed ``observe(t, velocity_ned, drag_k)`` before each command and ``command(t, accel_ned)``
    after it (the acceleration the command asks for, NED m/s^2); read ``estimate()``."""

    def __init__(
        self,
        delays=DELAYS_S,
        forgetting: float = 0.999,
        confident_rel_std: float = 0.1,
        min_samples: int = 50,
        min_excitation: float = 0.02,
        thin: int = 3,
    ) -> None:
        self.thin = max(int(thin), 1)
        self.delays = tuple(float(d) for d in delays)
        if not self.delays or min(self.delays) < 0.0:
            raise ValueError(f"identification delays: expected values >= 0, got {delays!r}")
        self.lam = float(forgetting)
        self.confident_rel_std = float(confident_rel_std)
        self.min_samples = int(min_samples)
        self.min_x2 = float(min_excitation) ** 2
        self.reset()

    def reset(self) -> None:
        """Forget everything learned."""
        self._h = [_Scalar() for _ in self.delays]  # horizontal (attitude lag)
        self._z = [_Scalar() for _ in self.delays]  # vertical (thrust lag)
        self._dt = 0.02
        self._confident = False
        self.restart()

    def restart(self) -> None:
        """Keep what was learned, forget the recent commands and poses (the loop restarts)."""
        self._cmds: deque = deque(maxlen=16)  # (t_sent, ux, uy, uz)
        self._prev = None  # (t, v, drag) of the previous pose
        self._prev_f = None  # (mean acceleration, mean horizontal velocity) of the last tick
        self._ticks = 0

    def command(self, t: float, accel_ned) -> None:
        """The command sent at ``t`` (it holds until the next one)."""
        cmds = self._cmds
        if cmds:  # the running integral of the held commands, at this command's start
            p = cmds[-1]
            h = t - p[0]
            c = (p[4] + p[1] * h, p[5] + p[2] * h, p[6] + p[3] * h)
        else:
            c = (0.0, 0.0, 0.0)
        cmds.append((t, accel_ned[0], accel_ned[1], accel_ned[2], c[0], c[1], c[2]))

    def _integral(self, t: float):
        """The integral of the held commands up to ``t`` (None before the first one)."""
        for e in reversed(self._cmds):
            if e[0] <= t + 1e-12:
                h = t - e[0]
                return (e[4] + e[1] * h, e[5] + e[2] * h, e[6] + e[3] * h)
        return None

    def observe(self, t: float, velocity_ned, drag_k: float = 0.0, usable: bool = True) -> None:
        """A pose at ``t`` (s): its velocity (NED, m/s); ``drag_k`` the current drag estimate.
        ``usable`` False keeps the sample out of the regression (e.g. while the hover thrust
        is still being learned: a wrong one scales every realized acceleration)."""
        v = (float(velocity_ned[0]), float(velocity_ned[1]), float(velocity_ned[2]))
        prev = self._prev
        self._prev = (t, v, drag_k)
        if prev is None:
            return
        t0, v0, _ = prev
        dt = t - t0
        if not dt > 1e-6:
            return
        self._dt += 0.05 * (dt - self._dt)
        inv = 1.0 / dt
        # Mean acceleration and velocity over the tick.
        acc = ((v[0] - v0[0]) * inv, (v[1] - v0[1]) * inv, (v[2] - v0[2]) * inv)
        vm = (0.5 * (v[0] + v0[0]), 0.5 * (v[1] + v0[1]))
        prev_f = self._prev_f
        self._prev_f = (acc, vm)
        if prev_f is None:
            return
        pa, pv = prev_f
        if not usable:
            return
        self._ticks += 1
        if self._confident and self._ticks % self.thin:
            return  # once confident, every ``thin``-th tick is enough to follow a change
        # The horizontal channel is taken across the velocity, where drag (-k v) has no part:
        # a small error of the drag estimate along the track is as large as the lag's own
        # signal there. Below 0.2 m/s (drag negligible) both axes are used with the estimate.
        sp = math.hypot(vm[0], vm[1])
        k = drag_k
        if sp > 0.2:
            nx, ny = -vm[1] / sp, vm[0] / sp
            horiz = ((nx, ny, k),)  # n . v = 0 now; n . v_prev is small
        else:
            horiz = ((1.0, 0.0, k), (0.0, 1.0, k))
        half = 0.5 * dt
        lam, mx = self.lam, self.min_x2
        integral = self._integral
        # What does not depend on the candidate delay: the measured channels.
        proj = [
            (nx, ny, nx * (acc[0] + kk * vm[0]) + ny * (acc[1] + kk * vm[1]),
             nx * (pa[0] + kk * pv[0]) + ny * (pa[1] + kk * pv[1]))
            for nx, ny, kk in horiz
        ]
        fz, pz = acc[2], pa[2]
        inv_dt = 1.0 / dt
        hs, zs = self._h, self._z
        for i, d in enumerate(self.delays):
            c0 = integral(t0 - d - half)
            if c0 is None:
                break  # longer delays reach further back
            c1 = integral(t - d - half)
            u0 = (c1[0] - c0[0]) * inv_dt
            u1 = (c1[1] - c0[1]) * inv_dt
            sh = hs[i]
            for nx, ny, fn, pn in proj:
                un = nx * u0 + ny * u1
                sh.update(pn - un, fn - un, lam, mx)
            u2 = (c1[2] - c0[2]) * inv_dt
            zs[i].update(pz - u2, fz - u2, lam, mx)

    def _rel_std(self, s: _Scalar, dt: float) -> float:
        if s.den <= 0.0 or s.n < 2:
            return math.inf
        alpha = s.num / s.den
        if not 0.0 < alpha < 1.0:
            return math.inf
        sigma2 = s.score / max(s.n, 1)  # prediction-error variance of this candidate
        std_alpha = math.sqrt(sigma2 / s.den)
        # tau = -dt / ln(alpha): d tau / d alpha = dt / (alpha ln(alpha)^2); relative: /tau.
        la = -math.log(alpha)
        return std_alpha / (alpha * la)

    def score_ratio(self, delay: float) -> float:
        """The best candidate's prediction-error score over that of the candidate nearest to
        ``delay`` (1 when that one is the best; lower: the best predicts clearly better)."""
        scores = [h.score for h in self._h]
        j = min(range(len(self.delays)), key=lambda i: abs(self.delays[i] - delay))
        return min(scores) / scores[j] if scores[j] > 0.0 else 1.0

    def estimate(self) -> Identified:
        """The best delay's time constants; ``confident`` per the class docstring."""
        # The delay is chosen on the horizontal channel: the vertical one also carries the
        # hover-thrust error while that is being learned.
        scores = [h.score for h in self._h]
        best = min(range(len(scores)), key=scores.__getitem__)
        dt = self._dt
        sh, sz = self._h[best], self._z[best]
        a_h = sh.num / sh.den if sh.den > 0.0 else 0.0
        a_z = sz.num / sz.den if sz.den > 0.0 else 0.0
        rel_h, rel_z = self._rel_std(sh, dt), self._rel_std(sz, dt)
        ranked = sorted(scores)
        ratio = ranked[0] / ranked[1] if len(ranked) > 1 and ranked[1] > 0.0 else 0.0
        lim = self.confident_rel_std
        confident = rel_h <= lim and sh.n >= self.min_samples
        thrust_ok = rel_z <= lim and sz.n >= self.min_samples
        self._confident = confident
        return Identified(
            _tau(a_h, dt), _tau(a_z, dt), self.delays[best], confident, thrust_ok, rel_h, rel_z,
            ratio,
        )


class InnerLoopAdaptation:
    """The inner-loop values in use, switched to the identified ones with hysteresis.

    Starts from the configured ``(tau_attitude, tau_thrust, delay)``. Every ``check_every``
    observations the identifier's estimate is read; after ``confirmations`` confident reads in
    a row, a time constant that differs by more than ``min_change`` (relative) or a delay that
    differs by ``min_delay_change`` s or more and predicts better (score ratio below
    ``delay_score_ratio`` against the delay in use) replaces the value in use (the thrust lag
    only when it is confident itself). ``observe`` returns True when the values in use changed.
    """

    def __init__(
        self,
        tau_attitude: float,
        tau_thrust: float,
        delay: float,
        identifier: InnerLoopIdentifier | None = None,
        check_every: int = 10,
        confirmations: int = 3,
        min_change: float = 0.15,
        min_delay_change: float = 0.01,
        delay_score_ratio: float = 0.8,
    ) -> None:
        self.delay_score_ratio = float(delay_score_ratio)
        self.identifier = InnerLoopIdentifier() if identifier is None else identifier
        self.configured = (float(tau_attitude), float(tau_thrust), float(delay))
        self.check_every = int(check_every)
        self.confirmations = int(confirmations)
        self.min_change = float(min_change)
        self.min_delay_change = float(min_delay_change)
        self.reset()

    def reset(self) -> None:
        """Back to the configured values; forget what was identified."""
        self.identifier.reset()
        self.in_use = self.configured
        self.identified = False  # some value in use comes from the identifier
        self.last: Identified | None = None
        self._count = 0
        self._streak = 0

    def restart(self) -> None:
        """The loop restarts: keep the values and what was learned, drop the recent history."""
        self.identifier.restart()

    def command(self, t: float, accel_ned) -> None:
        self.identifier.command(t, accel_ned)

    def observe(self, t: float, velocity_ned, drag_k: float, usable: bool = True) -> bool:
        self.identifier.observe(t, velocity_ned, drag_k, usable)
        self._count += 1
        if self._count < self.check_every:
            return False
        self._count = 0
        est = self.last = self.identifier.estimate()
        self._streak = self._streak + 1 if est.confident else 0
        if self._streak < self.confirmations:
            return False
        tau_a, tau_t, delay = self.in_use
        new_a = est.tau_attitude if abs(est.tau_attitude - tau_a) > self.min_change * tau_a else tau_a
        new_t = tau_t
        if est.thrust_confident and abs(est.tau_thrust - tau_t) > self.min_change * tau_t:
            new_t = est.tau_thrust
        new_d = delay
        if (
            abs(est.delay - delay) >= self.min_delay_change - 1e-12
            and self.identifier.score_ratio(delay) < self.delay_score_ratio
        ):
            new_d = est.delay
        if (new_a, new_t, new_d) == self.in_use:
            return False
        self.in_use = (new_a, new_t, new_d)
        self.identified = True
        return True
