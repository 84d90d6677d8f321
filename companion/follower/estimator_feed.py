"""Feeds the in-flight estimators from the commands and the poses (our addition; SPEC §8).

The hover-thrust estimator (eq. 3.38's vertical axis, ``HoverThrustEstimator``) is updated
every tick; the drag estimator (``DragEstimator``) on accelerations averaged over a window
(velocity differences are noisy at the control rate). The expected values come from the
``InnerLoopModel``'s realized channels (NED acceleration, vertical thrust), averaged over the
same span. Pure float arithmetic.
"""

from __future__ import annotations

from companion.follower.attitude import HoverThrustEstimator
from companion.follower.drag import DragEstimator

__all__ = ["EstimatorFeed"]


class EstimatorFeed:
    """``update(dt, v, a_meas, before, after)`` once per tick, ``before``/``after`` the model's
    channels at the start and the end of the tick; either estimator may be None (off)."""

    def __init__(
        self,
        hover: HoverThrustEstimator | None,
        drag: DragEstimator | None,
        window_s: float,
    ) -> None:
        self.hover = hover
        self.drag = drag
        self.window_s = float(window_s)
        self.reset()

    def reset(self) -> None:
        """Forget the partial window (the loop restarts)."""
        self._prev_velocity = None
        self._win = [0.0] * 9  # window sums: model channels, velocity xy, measured accel
        self._win_t = 0.0
        self._win_v0 = None

    def update(self, dt, v, a_meas, before, after) -> None:
        """Feed the hover estimator every tick and the drag estimator over ``estimator_window_s``.

        The measured acceleration is the given one, or the velocity change over the tick
        (window); the expected one is the inner-loop model's, averaged over the same span.
        """
        pv = self._prev_velocity
        self._prev_velocity = v
        if pv is None:
            self._win_v0 = v
            return
        if dt <= 0.0:
            return
        if self.hover is not None:
            # Every tick (a 5x error must be caught within a few ticks, issue 11 item 2), with
            # the noise of a one-tick velocity difference scaled from that of the window.
            az = a_meas[2] if a_meas is not None else (v[2] - pv[2]) / dt
            scale = max(self.window_s / dt, 1.0)
            self.hover.update(dt, 0.5 * (before[3] + after[3]), az, noise_scale=scale)
        w = self._win
        h = 0.5 * dt
        w[0] += h * (before[0] + after[0])
        w[1] += h * (before[1] + after[1])
        w[2] += h * (before[2] + after[2])
        w[3] += h * (before[3] + after[3])
        w[4] += h * (v[0] + pv[0])
        w[5] += h * (v[1] + pv[1])
        if a_meas is not None:
            w[6] += dt * a_meas[0]
            w[7] += dt * a_meas[1]
            w[8] += dt * a_meas[2]
        self._win_t += dt
        t = self._win_t
        if t < self.window_s - 1e-9:
            return
        if a_meas is not None:
            am = (w[6] / t, w[7] / t, w[8] / t)
        else:
            v0 = self._win_v0
            am = ((v[0] - v0[0]) / t, (v[1] - v0[1]) / t, (v[2] - v0[2]) / t)
        if self.drag is not None:
            self.drag.update(t, (w[4] / t, w[5] / t), (am[0] - w[0] / t, am[1] - w[1] / t))
        self._win = [0.0] * 9
        self._win_t = 0.0
        self._win_v0 = v
