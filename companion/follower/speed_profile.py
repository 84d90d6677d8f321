"""The speed profile of the virtual target at one path point (thesis eq. 3.31; SPEC §7).

``v_d = V_des / (||p'|| (1 + K ||p''||))``, with our optional lateral-acceleration factor; the
derivative with respect to ``gamma`` for the feed-forward ``h(gamma)`` of eq. 3.35. Plain float
arithmetic.
"""

from __future__ import annotations

import math

from companion.follower.bspline import SplinePoint

__all__ = ["speed_profile", "TINY", "LATERAL_SHARPNESS"]

TINY = 1e-9
#: the exponent ``n`` of the lateral-acceleration factor (the code writes ``x ** 4`` out)
LATERAL_SHARPNESS = 4


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def speed_profile(
    pt: SplinePoint,
    v_des: float,
    curvature_gain: float = 0.0,
    max_lateral_acceleration: float = 0.0,
) -> tuple[float, float, float]:
    """Eq. 3.31: ``v_d = V_des / (||p'|| (1 + K ||p''||))``, times the optional lateral factor.

    Returns ``(v_d, dv_d/dgamma, ||p'||)``; the arc speed is ``v_d ||p'||`` (``V_des`` where
    ``||p'||`` vanishes). The derivative uses the spline's third derivative
    (exact for a cubic). With ``max_lateral_acceleration > 0`` (SPEC §7 choice, ours) the arc
    speed is multiplied by ``(1 + x^n)^(-1/(2n))``, ``x = V^2 kappa / a_lat``, ``n =
    LATERAL_SHARPNESS``: a smooth ``min(V, sqrt(a_lat / kappa))`` that flies ``V`` wherever the
    curve allows it (98 % of ``V`` at ``x = 1/2``) and slows only where ``V^2 kappa``
    approaches ``a_lat`` (issue 19; the earlier ``n = 2`` gave 89 % at ``x = 1/2``). A vanishing
    ``||p'||`` is floored (the caller caps the ``gamma`` step), so nothing here is ever NaN.
    """
    d1, d2, d3 = pt.d1, pt.d2, pt.d3
    ax, ay, az = d1
    bx, by, bz = d2
    q = math.sqrt(ax * ax + ay * ay + az * az)
    if q < TINY:
        return v_des / TINY, 0.0, q
    dq = (ax * bx + ay * by + az * bz) / q  # d||p'||/dgamma
    log_rate = -dq / q  # d(log v_d)/dgamma, accumulated below
    scale = 1.0
    if curvature_gain > 0.0:
        w = math.sqrt(_dot(d2, d2))
        dw = _dot(d2, d3) / w if w > TINY else 0.0
        scale /= 1.0 + curvature_gain * w
        log_rate -= curvature_gain * dw / (1.0 + curvature_gain * w)
    if max_lateral_acceleration > 0.0:
        # c = p' x p'' and d||c||/dgamma = c . (p' x p''') / ||c||, written out (hot path).
        cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        cn = math.sqrt(cx * cx + cy * cy + cz * cz)
        q3 = q * q * q
        kappa = cn / q3
        if cn > TINY:
            ex, ey, ez = d3
            dcn = (
                cx * (ay * ez - az * ey) + cy * (az * ex - ax * ez) + cz * (ax * ey - ay * ex)
            ) / cn
        else:
            dcn = 0.0
        dkappa = dcn / q3 - 3.0 * cn * dq / (q3 * q)
        k = v_des * v_des / max_lateral_acceleration
        x = min(k * kappa, 1e12)  # x^4 stays finite (the factor is 1e-6 there)
        x3 = x * x * x
        xn = x3 * x  # x ** LATERAL_SHARPNESS, written out (hot path)
        scale *= (1.0 + xn) ** (-0.5 / LATERAL_SHARPNESS)
        log_rate -= 0.5 * x3 / (1.0 + xn) * k * dkappa
    v_d = v_des * scale / q
    return v_d, v_d * log_rate, q
