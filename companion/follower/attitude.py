"""Desired acceleration to attitude and normalized thrust (thesis §3.3.4; SPEC §8).

Double integrator in NED (eq. 3.38): ``p'' = -(Z/m) R e3 + g e3``, ``R = Rz(psi) Ry(theta) Rx(phi)``
(body FRD to NED). ``u* = -m Rz(psi)^T (u_des - g e3)``, ``Z = ||u*||`` (eq. 3.42–3.43),
``phi = asin(-u*_2 / Z)`` (eq. 3.45), ``theta = atan2(u*_1, u*_3)`` (SPEC §8 erratum of eq. 3.46).
SPEC §8 choice: linear thrust model ``thrust = clip(hover_thrust * Z / (m g), t_min, t_max)``;
the tilt is limited (default 35 deg) keeping the vertical component, as PX4 does.

``HoverThrustEstimator`` learns the hover thrust in flight from the vertical acceleration error,
a one-state Kalman filter like PX4's ``mc_hover_thrust_estimator``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = [
    "GRAVITY",
    "AttitudeCommand",
    "acceleration_to_attitude",
    "quaternion_from_euler",
    "HoverThrustEstimator",
]

GRAVITY = 9.80665  # m/s^2, standard gravity (PX4's CONSTANTS_ONE_G)


class AttitudeCommand(NamedTuple):
    """What goes into ``SET_ATTITUDE_TARGET``, plus what it should produce.

    ``quaternion`` is Hamilton ``(w, x, y, z)``, body FRD to NED; ``thrust`` is normalized 0..1;
    ``collective`` is ``Z`` in newtons (after the limits); ``acceleration_ned`` is the
    acceleration the double integrator of eq. 3.38 gets from this command (after the limits)
    when the hover thrust is right.
    """

    roll: float
    pitch: float
    yaw: float
    quaternion: tuple[float, float, float, float]
    thrust: float
    collective: float
    acceleration_ned: tuple[float, float, float]
    limited: bool  # the tilt or thrust limit changed the command


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Eq. 3.39: the unit quaternion ``(w, x, y, z)`` of ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:  # one hemisphere, for readable logs
        n = -n
    return (w / n, x / n, y / n, z / n)


def _check_finite(name: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{name}: not finite: {values!r}")


def acceleration_to_attitude(
    u_des_ned,
    yaw: float,
    mass: float,
    hover_thrust: float,
    max_tilt: float = math.radians(35.0),
    thrust_min: float = 0.05,
    thrust_max: float = 0.95,
    g: float = GRAVITY,
) -> AttitudeCommand:
    """Eq. 3.40–3.46: attitude and normalized thrust that realize ``u_des_ned`` (m/s^2, NED).

    ``yaw`` and ``max_tilt`` in radians, ``mass`` in kg, ``hover_thrust`` normalized (0, 1).
    A NaN or infinite input raises ValueError; the output is always finite.
    """
    ux, uy, uz = u_des_ned
    ux, uy, uz = float(ux), float(uy), float(uz)
    if not (math.isfinite(ux) and math.isfinite(uy) and math.isfinite(uz)):
        raise ValueError(f"u_des_ned: not finite: {(ux, uy, uz)!r}")
    if not (math.isfinite(yaw) and math.isfinite(mass) and math.isfinite(hover_thrust)):
        raise ValueError(f"yaw/mass/hover_thrust: not finite: {(yaw, mass, hover_thrust)!r}")
    if mass <= 0.0:
        raise ValueError(f"mass: must be > 0, got {mass!r}")
    if not 0.0 < hover_thrust < 1.0:
        raise ValueError(f"hover_thrust: must be in (0, 1), got {hover_thrust!r}")
    if not 0.0 < max_tilt < 0.5 * math.pi:
        raise ValueError(f"max_tilt: must be in (0, pi/2) rad, got {max_tilt!r}")
    if not 0.0 <= thrust_min < thrust_max <= 1.0:
        raise ValueError(f"thrust limits: need 0 <= min < max <= 1, got {thrust_min}, {thrust_max}")
    # Eq. 3.42: u* = -m Rz(psi)^T (u_des - g e3).
    cy, sy = math.cos(yaw), math.sin(yaw)
    fx, fy, fz = -mass * ux, -mass * uy, -mass * (uz - g)
    u1 = cy * fx + sy * fy
    u2 = -sy * fx + cy * fy
    u3 = fz
    limited = False
    # Tilt limit (SPEC §8 choice): keep the vertical component, shorten the horizontal one.
    z_per_thrust = mass * g / hover_thrust  # newtons per unit of normalized thrust
    u3_min = thrust_min * z_per_thrust * math.cos(max_tilt)
    if u3 < u3_min:
        u3 = u3_min
        limited = True
    horiz = math.hypot(u1, u2)
    horiz_max = u3 * math.tan(max_tilt)
    if horiz > horiz_max:
        k = horiz_max / horiz
        u1 *= k
        u2 *= k
        limited = True
    z = math.sqrt(u1 * u1 + u2 * u2 + u3 * u3)  # eq. 3.43
    thrust = hover_thrust * z / (mass * g)
    if thrust > thrust_max or thrust < thrust_min:
        thrust = min(max(thrust, thrust_min), thrust_max)
        z = thrust * z_per_thrust
        limited = True
    # Eq. 3.44-3.46 (with the pitch erratum).
    roll = math.asin(max(-1.0, min(1.0, -u2 / math.sqrt(u1 * u1 + u2 * u2 + u3 * u3))))
    pitch = math.atan2(u1, u3)
    q = quaternion_from_euler(roll, pitch, yaw)
    # The acceleration this command gives under eq. 3.38 (R e3 = third column of eq. 3.39):
    # with the angles above, cos(roll) sin(pitch) = u1/|u|, sin(roll) = -u2/|u| and
    # cos(roll) cos(pitch) = u3/|u|, so no trigonometry is needed.
    inv_n = 1.0 / math.sqrt(u1 * u1 + u2 * u2 + u3 * u3)
    r13 = (u1 * cy - u2 * sy) * inv_n
    r23 = (u1 * sy + u2 * cy) * inv_n
    r33 = u3 * inv_n
    a = z / mass
    accel = (-a * r13, -a * r23, -a * r33 + g)
    return AttitudeCommand(roll, pitch, yaw, q, thrust, z, accel, limited)


class HoverThrustEstimator:
    """Learns the normalized hover thrust from the vertical acceleration error.

    Measurement model (NED, z down): ``a_z = g - g * T_v * theta`` with ``theta = 1 / h``, where
    ``T_v`` is the normalized thrust projected on the vertical (``thrust * cos(roll) cos(pitch)``)
    that was *acting* when ``a_z`` was measured and ``h`` the hover thrust (the linear thrust
    model of SPEC §8). The model is linear in ``theta``, so a one-state Kalman filter on
    ``theta`` (PX4's ``mc_hover_thrust_estimator`` filters ``h`` instead) is exact however far
    the initial guess is: a 5x error is corrected in a few updates. Random-walk process noise
    ``process_noise`` (on ``h``, 1/s^0.5) and measurement noise ``accel_noise`` (m/s^2);
    ``initial_std`` is the spread of ``h``. The estimate is clamped to ``[h_min, h_max]``
    (default 0.05-0.95). An innovation above ``gate`` standard deviations is an outlier: its
    measurement noise is inflated until it sits on the gate (a bounded step). A second one in
    a row on the same side means the estimate is wrong: the spread of ``theta`` is widened
    instead, so a large true error is followed at once (our choice).
    """

    def __init__(
        self,
        hover_thrust: float,
        initial_std: float = 0.1,
        process_noise: float = 0.01,
        accel_noise: float = 0.5,
        h_min: float = 0.05,
        h_max: float = 0.95,
        gate: float = 3.0,
        g: float = GRAVITY,
    ) -> None:
        _check_finite("hover_thrust", hover_thrust, initial_std, process_noise, accel_noise)
        if not 0.0 < h_min < h_max < 1.0:
            raise ValueError("hover thrust bounds: need 0 < h_min < h_max < 1")
        if not h_min <= hover_thrust <= h_max:
            raise ValueError(f"hover_thrust: {hover_thrust!r} outside [{h_min}, {h_max}]")
        if initial_std < 0.0 or process_noise < 0.0 or accel_noise <= 0.0:
            raise ValueError("hover estimator: need initial_std, process_noise >= 0, accel_noise > 0")
        self.h_min, self.h_max = h_min, h_max
        self.process_noise = process_noise
        self.accel_noise = accel_noise
        self.gate = gate
        self.g = g
        self._initial = (hover_thrust, initial_std)
        self.reset()

    def reset(self, hover_thrust: float | None = None) -> None:
        """Restart from ``hover_thrust`` (default: the initial value) with the initial spread."""
        h0, std = self._initial
        h = float(h0 if hover_thrust is None else hover_thrust)
        _check_finite("hover_thrust", h)
        self.hover_thrust = min(max(h, self.h_min), self.h_max)
        self._theta = 1.0 / self.hover_thrust
        # The spread of theta = 1/h from that of h: the larger side of the interval h +- std.
        lo = max(self.hover_thrust - std, 0.5 * self.h_min)
        s_theta = 1.0 / lo - self._theta
        self.variance = s_theta * s_theta  # of theta
        self.innovation = 0.0
        self._gated = 0.0  # the last innovation, if it was beyond the gate

    @property
    def std(self) -> float:
        """Standard deviation of the hover-thrust estimate (linearized), normalized thrust."""
        return math.sqrt(self.variance) * self.hover_thrust * self.hover_thrust

    def update(
        self, dt: float, thrust_vertical: float, accel_z_ned: float, noise_scale: float = 1.0
    ) -> float:
        """One filter step; returns the new hover-thrust estimate. ``noise_scale`` multiplies
        the variance of ``accel_noise`` (e.g. window / dt for a one-tick velocity difference);
        +inf (a velocity difference over a denormal dt) is a measurement without information:
        no correction, whatever ``accel_z_ned`` (then often infinite) says."""
        blind = noise_scale == math.inf
        if not (
            math.isfinite(dt) and math.isfinite(thrust_vertical)
            and (blind or (math.isfinite(accel_z_ned) and math.isfinite(noise_scale)))
        ):
            raise ValueError(
                f"hover estimator input: not finite: {(dt, thrust_vertical, accel_z_ned)!r}"
            )
        if dt < 0.0:
            raise ValueError(f"dt: must be >= 0, got {dt!r}")
        th = self._theta
        q = self.process_noise * th * th  # h random walk mapped onto theta
        self.variance = min(self.variance + q * q * dt, 1e4)
        if thrust_vertical <= 0.0 or blind:
            return self.hover_thrust
        jac = -self.g * thrust_vertical  # d a_z / d theta
        r = accel_z_ned - (self.g - self.g * thrust_vertical * th)
        p = self.variance
        noise = self.accel_noise * self.accel_noise * max(noise_scale, 1e-6)
        s = jac * jac * p + noise
        g2 = self.gate * self.gate
        if r * r > g2 * s:
            if self._gated * r > 0.0:
                # Two outliers in a row on the same side: the state is wrong, not the
                # measurement. Widen the spread until the innovation sits on the gate.
                p = (r * r / g2 - noise) / (jac * jac)
            else:  # a single outlier: inflate its noise onto the gate (a bounded step)
                noise = r * r / g2 - jac * jac * p
            s = jac * jac * p + noise
            self._gated = r
        else:
            self._gated = 0.0
        k = p * jac / s
        self.innovation = r
        th += k * r
        self.variance = max((1.0 - k * jac) * p, 1e-12)
        self._theta = min(max(th, 1.0 / self.h_max), 1.0 / self.h_min)
        self.hover_thrust = 1.0 / self._theta
        return self.hover_thrust
