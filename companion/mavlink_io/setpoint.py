"""The attitude setpoint guard: nothing NaN, non-unit, too tilted or out of band is sent.

``check_attitude_setpoint`` is the single gate every ``SET_ATTITUDE_TARGET`` goes through on
both backends. It refuses (``SetpointError``, a ``ValueError``) a quaternion that is not four
finite numbers with norm within ``unit_tolerance`` of 1, a tilt (angle between body down and
NED down) above ``max_tilt_rad``, and a thrust that is not finite or outside
[``thrust_min``, ``thrust_max``] (a subset of [0, 1], normalized multicopter thrust, SPEC §9).
Accepted quaternions are renormalized and put in the w >= 0 hemisphere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from mavwire.frames import euler_from_quat as quaternion_to_euler

__all__ = ["SetpointLimits", "SetpointError", "check_attitude_setpoint", "quaternion_to_euler"]


class SetpointError(ValueError):
    """An attitude/thrust setpoint refused before it reached the wire."""


@dataclass(frozen=True)
class SetpointLimits:
    """Bounds of the attitude setpoint guard (thrust normalized 0..1, angles radians)."""

    thrust_min: float = 0.0
    thrust_max: float = 1.0
    max_tilt_rad: float = math.pi
    unit_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        vals = (self.thrust_min, self.thrust_max, self.max_tilt_rad, self.unit_tolerance)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            raise ValueError("setpoint limits must be finite numbers")
        if not 0.0 <= self.thrust_min <= self.thrust_max <= 1.0:
            raise ValueError("setpoint limits need 0 <= thrust_min <= thrust_max <= 1")
        if not 0.0 < self.max_tilt_rad <= math.pi or not 0.0 < self.unit_tolerance < 0.5:
            raise ValueError("setpoint limits: max_tilt_rad in (0, pi], unit_tolerance in (0, 0.5)")


def check_attitude_setpoint(q_wxyz: Sequence[float], thrust: float,
                            limits: SetpointLimits) -> tuple[tuple[float, float, float, float],
                                                             float]:
    """Return the (normalized quaternion, thrust) to send, or raise ``SetpointError``."""
    try:
        if len(q_wxyz) != 4:
            raise SetpointError(f"quaternion must have 4 components, got {len(q_wxyz)}")
        w, x, y, z = (float(v) for v in q_wxyz)
        thrust = float(thrust)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, SetpointError):
            raise
        raise SetpointError(f"setpoint is not numeric: {exc}") from None
    if not (math.isfinite(w) and math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise SetpointError(f"quaternion has a non-finite component: {[w, x, y, z]}")
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    if abs(norm - 1.0) > limits.unit_tolerance:
        raise SetpointError(f"quaternion is not unit (norm {norm:.6g})")
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    if limits.max_tilt_rad < math.pi:
        cos_tilt = 1.0 - 2.0 * (x * x + y * y)
        if cos_tilt < math.cos(limits.max_tilt_rad):
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, cos_tilt))))
            raise SetpointError(f"tilt {tilt:.1f} deg is beyond the limit "
                                f"{math.degrees(limits.max_tilt_rad):.1f} deg")
    if not math.isfinite(thrust) or not limits.thrust_min <= thrust <= limits.thrust_max:
        raise SetpointError(f"thrust {thrust!r} is outside "
                            f"[{limits.thrust_min}, {limits.thrust_max}]")
    return (w, x, y, z), thrust
