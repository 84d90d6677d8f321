"""``Follower``: the whole outer loop for one control tick (thesis §3.3.2–3.3.4).

Waypoints in, attitude and normalized thrust out, ready for ``SET_ATTITUDE_TARGET``::

    follower = Follower(FollowerConfig(), mass_kg=1.0, hover_thrust=0.49)
    follower.append_waypoint((-3.0, -4.0, -1.0))        # NED metres
    ...
    cmd = follower.tick(dt, position_ned, velocity_ned)  # once per pose message
    send(cmd.quaternion, cmd.thrust)
    if follower.remaining_segments < 2.0:                # the path is running out
        follower.append_waypoint(planner.next_waypoint())

One tick: the virtual target advances along the ``StreamingBSpline`` (slowed by the error of
the previous tick, eq. 3.26–3.31), the ``PathFollower`` computes ``u_des`` (eq. 3.36), and
``acceleration_to_attitude`` turns it into attitude and thrust (eq. 3.40–3.46), using the hover
thrust learned by the ``HoverThrustEstimator``. ``law = "compensated"`` (default) also runs an
``InnerLoopModel`` of the autopilot (delay + first-order lag, identified in flight by
``InnerLoopAdaptation`` unless ``identify`` is off): errors at the state predicted for when the
command takes effect, feed-forward looked ahead by the lag (plus the drag learned by the
``DragEstimator``), lag terms in ``PathFollower``. ``law = "thesis"`` is eq. 3.36 exactly.

Pure numerics: time enters only as ``dt`` (s, vehicle timestamps). NaN or infinite inputs raise
ValueError; outputs are always finite. Yaw: constant, or a ``YawPlanner``'s (issue 15).
"""

from __future__ import annotations

import math
from companion.config import FollowerConfig
from companion.follower.attitude import HoverThrustEstimator
from companion.follower.bspline import StreamingBSpline
from companion.follower.command import FollowerCommand
from companion.follower.drag import DragEstimator
from companion.follower.estimator_feed import EstimatorFeed
from companion.follower.fast_tick import FastTick
from companion.follower.handover import HandoverBlend
from companion.follower.identification import InnerLoopAdaptation
from companion.follower.inner_loop_model import InnerLoopModel
from companion.follower.path_following import PathFollower
from companion.follower.reference_tick import reference_tick
from companion.follower.virtual_target import VirtualTarget
from companion.follower.yaw import YawPlanner

__all__ = ["Follower", "FollowerCommand"]


class Follower:
    """Spline + virtual target + path-following law + attitude conversion, tick by tick.

    ``config`` is a ``FollowerConfig``; ``mass_kg`` and ``hover_thrust`` come from the
    ``VehicleConfig``. The follower assumes the vehicle is airborne: the mission calls
    ``reset()`` (and ``begin_handover``) before handing control to it.

    Streaming: ``remaining_segments`` is the path left ahead of the target (segments, about
    one waypoint spacing each); append waypoints while it is still >= 2 or so and the target
    never stops. If it runs out, the target brakes (``braking_deceleration``) and waits on the
    last point (``waiting_at_end``) until a waypoint arrives, then starts again smoothly
    (``start_acceleration``). ``companion bench follower`` prints the cost of a tick.
    """

    def __init__(
        self,
        config: FollowerConfig | None = None,
        mass_kg: float = 1.0,
        hover_thrust: float = 0.49,
        yaw_planner: YawPlanner | None = None,
    ) -> None:
        cfg = FollowerConfig() if config is None else config
        if not (math.isfinite(mass_kg) and mass_kg > 0.0):
            raise ValueError(f"mass_kg: must be > 0, got {mass_kg!r}")
        if not (math.isfinite(hover_thrust) and 0.0 < hover_thrust < 1.0):
            raise ValueError(f"hover_thrust: must be in (0, 1), got {hover_thrust!r}")
        self.config = cfg
        self.mass = float(mass_kg)
        self.hover_thrust_initial = float(hover_thrust)
        self.compensated = cfg.law == "compensated"
        self.spline = StreamingBSpline()
        self.target = VirtualTarget(
            self.spline,
            v_des=cfg.v_des,
            sigmoid_c=cfg.sigmoid_c,
            curvature_gain=cfg.curvature_gain,
            max_lateral_acceleration=cfg.max_lateral_acceleration,
            start_acceleration=cfg.start_acceleration,
            braking_deceleration=cfg.braking_deceleration,
            max_gamma_step=cfg.max_gamma_step,
        )
        tau_d, tau_t = cfg.inner_loop_tau_s, cfg.thrust_tau_s
        self.law = PathFollower(
            kp=cfg.kp,
            ki=cfg.ki,
            kv=cfg.kv,
            max_acceleration=cfg.max_acceleration,
            integral_limit=cfg.integral_limit,
            lag=(tau_d, tau_d, tau_t) if self.compensated else (0.0, 0.0, 0.0),
            approach_speed=cfg.approach_speed,
        )
        self.model = InnerLoopModel((tau_d, tau_d, tau_t, tau_t), cfg.command_delay_s)
        self._tau_d, self._tau_t, self._delay = tau_d, tau_t, cfg.command_delay_s
        self.adaptation = None  # identification of the inner loop (issue 11 item 4)
        if self.compensated and cfg.identify:
            self.adaptation = InnerLoopAdaptation(tau_d, tau_t, cfg.command_delay_s)
        self._t = 0.0
        self._hover_prior = min(max(float(hover_thrust), 0.05), 0.95)
        self._handover: HandoverBlend | None = None
        self.estimator = HoverThrustEstimator(
            self._hover_prior,
            initial_std=cfg.hover_initial_std,
            process_noise=cfg.hover_process_noise,
            accel_noise=cfg.hover_accel_noise,
        )
        self.drag = None
        if self.compensated and cfg.drag_estimator:
            self.drag = DragEstimator(
                cfg.drag_initial,
                process_noise=cfg.drag_process_noise,
                accel_noise=cfg.drag_accel_noise,
            )
        self.feed = EstimatorFeed(
            self.estimator if cfg.hover_estimator else None, self.drag, cfg.estimator_window_s
        )
        self._yaw, self.yaw_planner, self.yaw_peak = math.radians(cfg.yaw_deg), yaw_planner, None  # issue 15
        self._max_tilt = math.radians(cfg.max_tilt_deg)
        self.reset(clear_path=True, reset_hover=True)
        self._fast = FastTick(self)

    # -- path -----------------------------------------------------------------------------------
    def append_waypoint(self, p_ned) -> None:
        """Add a waypoint (NED, m) at the end of the path; the first one is where it starts.

        The braking envelope samples the segment it completes now (the same values, sampled
        here rather than on the tick that first reaches it: ~0.1 ms off that tick)."""
        self.spline.append(p_ned)
        env = self.target._envelope
        if env is not None:
            env.prepare(self.spline.num_control_points - 4)

    def extend(self, points) -> None:
        """Add several waypoints in order."""
        for p in points:
            self.append_waypoint(p)

    @property
    def num_waypoints(self) -> int:
        return self.spline.num_waypoints

    @property
    def gamma(self) -> float:
        """The virtual target's path parameter."""
        return self.target.gamma

    @property
    def gamma_max(self) -> float:
        return self.spline.gamma_max

    @property
    def remaining_segments(self) -> float:
        """Path left ahead of the target, in segments (about one waypoint spacing each)."""
        return self.target.remaining_segments

    @property
    def waiting_at_end(self) -> bool:
        """True when the target has reached the end of the path and waits for waypoints."""
        return self.spline.num_waypoints > 0 and self.target.waiting_at_end

    @property
    def hover_thrust(self) -> float:
        """The hover thrust in use (the estimate when the estimator is on)."""
        if self.config.hover_estimator:
            return self.estimator.hover_thrust
        return self._hover_prior

    def seed_hover_thrust(self, value: float) -> None:
        """Set the hover thrust (normalized; the vehicle's ``MPC_THR_HOVER`` or a measured
        hover): the estimate restarts from it, and ``reset(reset_hover=True)`` returns to it."""
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"hover thrust seed: expected a number, got {value!r}") from None
        if not (math.isfinite(value) and 0.0 < value < 1.0):
            raise ValueError(f"hover thrust seed: must be in (0, 1), got {value!r}")
        self._hover_prior = min(max(value, self.estimator.h_min), self.estimator.h_max)
        self.estimator.reset(self._hover_prior)
        st = self.model.state
        self.model.reset((st[0], st[1], st[2], self.hover_thrust))

    def begin_handover(self, thrust: float, q_wxyz, blend_s: float = 1.0) -> None:
        """The autopilot was commanding ``thrust`` (normalized) and attitude ``q_wxyz`` (its
        ``ATTITUDE_TARGET``): the next command continues them and blends linearly to the
        follower's over ``blend_s`` seconds of tick ``dt``. If the vehicle hovers at the next
        tick (speed <= 0.3 m/s), the hover estimate is seeded from ``thrust``'s vertical part."""
        self._handover = HandoverBlend(thrust, q_wxyz, blend_s)

    @property
    def handover_active(self) -> bool:
        """True from ``begin_handover`` until a tick sends the follower's own command unblended."""
        return self._handover is not None

    def reset(self, clear_path: bool = False, reset_hover: bool = False) -> None:
        """Restart the loop: integral, inner-loop model, target at the path start (or no path).

        Call it on takeoff and after a failsafe. ``clear_path`` forgets the waypoints too;
        ``reset_hover`` forgets the learned hover thrust, drag and inner-loop values (kept by
        default: they describe the airframe, not the flight).
        """
        if clear_path:
            self.spline.clear()
        self.target.reset()
        self.law.reset()
        if reset_hover:
            self.estimator.reset(self._hover_prior)
            if self.drag is not None:
                self.drag.reset()
            if self.adaptation is not None:
                self.adaptation.reset()
                self._use_inner_loop(*self.adaptation.in_use)
        elif self.adaptation is not None:
            self.adaptation.restart()
        # Issue 11 bug: seed the thrust channel with the estimate in use, not the configured one.
        self.model.reset((0.0, 0.0, 0.0, self.hover_thrust))
        self._handover = None
        self._h_slow = self.hover_thrust
        self._prev_target = None
        self.feed.reset()

    # -- the tick -------------------------------------------------------------------------------
    def tick(self, dt: float, position_ned, velocity_ned, accel_ned=None) -> FollowerCommand:
        """One control step, ``dt`` seconds after the previous one (0 on the first tick).

        ``position_ned`` (m) and ``velocity_ned`` (m/s) are the vehicle's estimate;
        ``accel_ned`` (m/s^2, kinematic, NED) is optional: without it the hover-thrust
        estimator uses the difference of successive velocities. With no waypoint yet, the
        current position becomes the first waypoint (hold). Runs ``FastTick`` (issue 13).
        """
        return self._fast(dt, position_ned, velocity_ned, accel_ned)

    def tick_reference(self, dt: float, position_ned, velocity_ned, accel_ned=None) -> FollowerCommand:
        """``tick`` through each part's class (``reference_tick``): the same outputs to
        rounding; what the fast tick is tested against."""
        return reference_tick(self, dt, position_ned, velocity_ned, accel_ned)

    @property
    def inner_loop(self) -> tuple[float, float, float, bool]:
        """``(tau_attitude, tau_thrust, delay, identified)`` in use by the compensated law."""
        ad = self.adaptation
        return (self._tau_d, self._tau_t, self._delay, ad is not None and ad.identified)

    def _use_inner_loop(self, tau_d: float, tau_t: float, delay: float) -> None:
        self._tau_d, self._tau_t, self._delay = tau_d, tau_t, delay
        self.model.taus = (tau_d, tau_d, tau_t, tau_t)
        self.model.delay = delay
        self.law.set_lag((tau_d, tau_d, tau_t))

    def _seed_hover_from(self, tv: float | None) -> None:
        """At the first tick of a hand-over: the hover thrust ``tv`` seen in hover, if any."""
        if tv is not None:
            self._hover_prior = min(max(tv, self.estimator.h_min), self.estimator.h_max)
            self.estimator.reset(self._hover_prior)
            self.model.reset((0.0, 0.0, 0.0, tv))
