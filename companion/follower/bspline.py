"""Streaming uniform cubic B-spline path (thesis §3.1.5.B, §3.3.2; SPEC §6).

Waypoints are the control points ``P_0 .. P_{N-1}`` (3-D, NED metres; the altitude is a
coordinate like the others). Segment ``i = floor(gamma)``, ``t = gamma - i``::

    C(gamma) = 1/6 [t^3 t^2 t 1] M [P_i P_i+1 P_i+2 P_i+3]^T
    M = [[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 0, 3, 0], [1, 4, 1, 0]]

SPEC §6 erratum: the first waypoint is entered 3 times (not 4), so the path starts on it with its
tangent toward the next waypoint. ``gamma`` runs over ``[0, gamma_max]``, ``gamma_max = N - 3``
(the end of the last complete segment). Control points may be appended while the path is flown.

The hot path (``evaluate``) works on plain Python floats: each segment's coefficients in the
power basis are computed once, then one Horner pass per call; no numpy allocation.
"""

from __future__ import annotations

import math
from typing import Iterable, NamedTuple

import numpy as np

__all__ = ["StreamingBSpline", "SplinePoint", "BASIS_MATRIX", "FIRST_POINT_COPIES"]

#: Eq. 3.12: the uniform cubic B-spline basis matrix (times 1/6).
BASIS_MATRIX = np.array(
    [[-1.0, 3.0, -3.0, 1.0], [3.0, -6.0, 3.0, 0.0], [-3.0, 0.0, 3.0, 0.0], [1.0, 4.0, 1.0, 0.0]]
)
#: SPEC §6 erratum: the first waypoint is entered 3 times (the thesis says 4).
FIRST_POINT_COPIES = 3

Vec3 = tuple[float, float, float]


class SplinePoint(NamedTuple):
    """The path at one ``gamma``: value and derivatives with respect to ``gamma`` (NED, m)."""

    position: Vec3  # C(gamma)
    d1: Vec3  # dC/dgamma
    d2: Vec3  # d2C/dgamma2
    d3: Vec3  # d3C/dgamma3 (piecewise constant for a cubic)


def _finite_point(p, what: str) -> Vec3:
    try:
        x, y, z = (float(v) for v in p)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what}: expected 3 numbers (north, east, down), got {p!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ValueError(f"{what}: not finite: {(x, y, z)!r}")
    return (x, y, z)


class StreamingBSpline:
    """Uniform cubic B-spline whose control points arrive while it is flown.

    ``append(p)`` adds a waypoint (the first one is entered 3 times, SPEC §6); ``evaluate(gamma)``
    returns the position and the first three derivatives with respect to ``gamma``;
    ``gamma_max`` is ``N - 3``. With a single waypoint the path is that point (all derivatives 0).
    """

    def __init__(self, waypoints: Iterable | None = None) -> None:
        self._xs: list[float] = []
        self._ys: list[float] = []
        self._zs: list[float] = []
        self._waypoints = 0
        self._coef: dict[int, tuple] = {}  # segment_coefficients, per segment
        if waypoints is not None:
            for p in waypoints:
                self.append(p)

    # -- building ------------------------------------------------------------------------------
    def append(self, p_ned) -> None:
        """Add one waypoint (NED, m) as the next control point; NaN/inf raises ValueError."""
        x, y, z = _finite_point(p_ned, "waypoint")
        copies = FIRST_POINT_COPIES if not self._xs else 1
        for _ in range(copies):
            self._xs.append(x)
            self._ys.append(y)
            self._zs.append(z)
        self._waypoints += 1

    def extend(self, points: Iterable) -> None:
        """Append several waypoints in order."""
        for p in points:
            self.append(p)

    def clear(self) -> None:
        """Forget every control point."""
        self._xs.clear()
        self._ys.clear()
        self._zs.clear()
        self._waypoints = 0
        self._coef.clear()

    # -- queries -------------------------------------------------------------------------------
    @property
    def num_control_points(self) -> int:
        """``N``: control points including the repeated first waypoint."""
        return len(self._xs)

    @property
    def num_waypoints(self) -> int:
        """Waypoints appended (the first counted once)."""
        return self._waypoints

    def __len__(self) -> int:
        return self._waypoints

    @property
    def gamma_max(self) -> float:
        """SPEC §6 (erratum of eq. 3.30): ``N - 3``, the end of the last complete segment."""
        n = len(self._xs)
        return float(n - 3) if n > 3 else 0.0

    @property
    def control_points(self) -> np.ndarray:
        """A copy of the control points, shape ``(N, 3)``."""
        return np.column_stack([self._xs, self._ys, self._zs]) if self._xs else np.zeros((0, 3))

    @property
    def last_waypoint(self) -> Vec3 | None:
        """The most recently appended waypoint, or None."""
        if not self._xs:
            return None
        return (self._xs[-1], self._ys[-1], self._zs[-1])

    def _segment(self, gamma: float) -> tuple[int, float]:
        n = len(self._xs)
        if n < 4:
            return -1, 0.0
        if not math.isfinite(gamma):
            raise ValueError(f"gamma: not finite: {gamma!r}")
        g = min(max(gamma, 0.0), float(n - 3))
        i = min(int(g), n - 4)
        return i, g - i

    def evaluate(self, gamma: float) -> SplinePoint:
        """Eq. 3.12–3.14: C(gamma) and its derivatives, gamma clamped to ``[0, gamma_max]``."""
        if not self._xs:
            raise ValueError("the path has no waypoint yet")
        i, t = self._segment(gamma)
        if i < 0:  # only the copies of the first waypoint: a single point
            p = (self._xs[0], self._ys[0], self._zs[0])
            z = (0.0, 0.0, 0.0)
            return SplinePoint(p, z, z, z)
        (a0, a1, a2, a3, a4, a5, a6, b0, b1, b2, b3, b4, b5, b6,
         e0, e1, e2, e3, e4, e5, e6) = self.segment_coefficients(i)
        # Eq. 3.12-3.14 in the power basis, Horner's scheme (issue 13; FastTick does the same).
        return SplinePoint(
            (((a3 * t + a2) * t + a1) * t + a0, ((b3 * t + b2) * t + b1) * t + b0,
             ((e3 * t + e2) * t + e1) * t + e0),
            ((a6 * t + a4) * t + a1, (b6 * t + b4) * t + b1, (e6 * t + e4) * t + e1),
            (a5 * t + a4, b5 * t + b4, e5 * t + e4),
            (a5, b5, e5),
        )

    def segment_coefficients(self, i: int) -> tuple:
        """Eq. 3.12 of segment ``i`` (``0 <= i <= N - 4``) in the power basis, per axis (x, y,
        z) 7 floats: ``c0, c1, c2, c3`` of ``C(t) = c0 + c1 t + c2 t^2 + c3 t^3``, then ``2 c2``,
        ``6 c3`` (the third derivative) and ``3 c3``. Computed once per segment (a segment never
        changes once its four control points exist); the last 64 are kept."""
        c = self._coef.get(i)
        if c is not None:
            return c
        if len(self._coef) >= 64:
            self._coef.clear()
        out: list[float] = []
        for xs in (self._xs, self._ys, self._zs):
            x0, x1, x2, x3 = xs[i], xs[i + 1], xs[i + 2], xs[i + 3]
            k3 = -x0 + 3.0 * (x1 - x2) + x3
            k2 = x0 - 2.0 * x1 + x2
            out += ((x0 + 4.0 * x1 + x2) / 6.0, 0.5 * (x2 - x0), 0.5 * k2, k3 / 6.0, k2, k3, 0.5 * k3)
        c = tuple(out)
        self._coef[i] = c
        return c

    def position(self, gamma: float) -> Vec3:
        """Eq. 3.12: C(gamma) only (cheaper than ``evaluate``), gamma clamped."""
        if not self._xs:
            raise ValueError("the path has no waypoint yet")
        i, t = self._segment(gamma)
        if i < 0:
            return (self._xs[0], self._ys[0], self._zs[0])
        t2 = t * t
        t3 = t2 * t
        s = 1.0 / 6.0
        b0 = s * (-t3 + 3.0 * t2 - 3.0 * t + 1.0)
        b1 = s * (3.0 * t3 - 6.0 * t2 + 4.0)
        b2 = s * (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0)
        b3 = s * t3
        xs, ys, zs = self._xs, self._ys, self._zs
        return (
            b0 * xs[i] + b1 * xs[i + 1] + b2 * xs[i + 2] + b3 * xs[i + 3],
            b0 * ys[i] + b1 * ys[i + 1] + b2 * ys[i + 2] + b3 * ys[i + 3],
            b0 * zs[i] + b1 * zs[i + 1] + b2 * zs[i + 2] + b3 * zs[i + 3],
        )

    def evaluate_many(self, gammas) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. 3.12–3.14 in matrix form for many ``gamma``: arrays ``(k, 3)`` of C, C', C''.

        Vectorized with numpy (plots, tests); the control loop uses ``evaluate``.
        """
        g = np.atleast_1d(np.asarray(gammas, dtype=float))
        if not np.all(np.isfinite(g)):
            raise ValueError("gamma: not finite")
        pts = self.control_points
        n = len(pts)
        if n == 0:
            raise ValueError("the path has no waypoint yet")
        if n < 4:
            pts = np.vstack([pts, np.repeat(pts[-1:], 4 - n, axis=0)])
            n = 4
            g = np.zeros_like(g)
        g = np.clip(g, 0.0, n - 3.0)
        i = np.minimum(np.floor(g).astype(int), n - 4)
        t = g - i
        one, zero = np.ones_like(t), np.zeros_like(t)
        rows = (
            np.stack([t**3, t**2, t, one], axis=1),
            np.stack([3 * t**2, 2 * t, one, zero], axis=1),
            np.stack([6 * t, 2 * one, zero, zero], axis=1),
        )
        idx = i[:, None] + np.arange(4)[None, :]
        local = pts[idx]  # (k, 4, 3)
        return tuple(
            np.einsum("kj,ji,kid->kd", r, BASIS_MATRIX / 6.0, local) for r in rows
        )  # type: ignore[return-value]
