"""The braking envelope of the virtual target: the speed from which it can still stop in time
(SPEC §7 choice, ours; issue 11 transit bug, issue 12 item 2).

Every complete segment of the ``StreamingBSpline`` is sampled once (a segment never changes
once its four control points exist, so waypoints appended late only add segments): at each
sample the profile arc speed ``s_k`` of eq. 3.31 (with the lateral limit) and the arc length
``o_k`` from the segment start. A cusp (``||p'|| = 0``) or a reversal (the tangent turns by more
than 90 deg between two samples; its turning point is located by a ternary search on
``||p'||``) is a point where the speed must be 0. A speed limit ``s_k`` at distance ``d``
ahead allows ``sqrt(s_k^2 + 2 a d)`` now; so each segment keeps
``E = min_k (s_k^2 + 2 a o_k)`` (and the same suffix minima inside it), and the limit at a
point is ``sqrt(min_j (E_j + 2 a d_j))`` over the segments ahead within the braking reach, the
samples ahead in the current segment and the end of the path (speed 0). Pure float arithmetic.
"""

from __future__ import annotations

import math
from bisect import bisect_right

from companion.follower.bspline import StreamingBSpline
from companion.follower.speed_profile import TINY, speed_profile

__all__ = ["BrakingEnvelope", "SAMPLES_PER_SEGMENT"]

SAMPLES_PER_SEGMENT = 16


def _dist(a, b) -> float:
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)


def _within_segment(ts, offs, env, length: float, t: float, two_a: float) -> tuple[float, float]:
    """Within one segment's samples (``ts`` parameters, ``offs`` arc offsets, ``env`` the squared
    speed limits there, ``length`` its arc length): the squared limit from the samples ahead of
    ``t`` in it (``inf`` if none) and the arc offset ``cur`` at ``t``."""
    k = bisect_right(ts, t)
    if k < len(ts):
        t0 = ts[k - 1] if k > 0 else 0.0
        o0 = offs[k - 1] if k > 0 else 0.0
        span = ts[k] - t0
        cur = o0 + (offs[k] - o0) * ((t - t0) / span if span > 0.0 else 0.0)
        return env[k] + two_a * (offs[k] - cur), cur
    return math.inf, length


class BrakingEnvelope:
    """``limit(gamma)``: the highest arc speed (m/s) from which braking at ``deceleration``
    (m/s^2) meets every lower speed ahead and stops on ``gamma_max``; ``inf`` if none binds."""

    def __init__(
        self,
        spline: StreamingBSpline,
        v_des: float,
        deceleration: float,
        curvature_gain: float = 0.0,
        max_lateral_acceleration: float = 0.0,
    ) -> None:
        if not (math.isfinite(deceleration) and deceleration > 0.0):
            raise ValueError(f"braking deceleration: must be > 0, got {deceleration!r}")
        self.spline = spline
        self.v_des = v_des
        self.a = deceleration
        self.curvature_gain = curvature_gain
        self.max_lateral_acceleration = max_lateral_acceleration
        self.reset()

    def reset(self) -> None:
        """Forget the sampled segments (the path was cleared)."""
        # Per segment: (sample t's, arc offsets, suffix envelopes, segment length).
        self._segments: list[tuple[list[float], list[float], list[float], float]] = []
        self._ahead_key: tuple | None = None  # limit_cached's segment: (i, N, its ahead list)

    def _speed_at(self, gamma: float) -> tuple[float, tuple]:
        pt = self.spline.evaluate(gamma)
        v_d, _, q = speed_profile(pt, self.v_des, self.curvature_gain, self.max_lateral_acceleration)
        if q <= TINY:
            return (0.0 if gamma > 0.0 else self.v_des), pt
        return min(v_d * q, self.v_des), pt

    def _reversal(self, j: int, t0: float, t1: float) -> float:
        """The ``t`` of the smallest ``||p'||`` within ``[t0, t1]`` of segment ``j``."""
        ev = self.spline.evaluate
        for _ in range(30):
            m0 = t0 + (t1 - t0) / 3.0
            m1 = t1 - (t1 - t0) / 3.0
            d0, d1 = ev(j + m0).d1, ev(j + m1).d1
            if d0[0] ** 2 + d0[1] ** 2 + d0[2] ** 2 < d1[0] ** 2 + d1[1] ** 2 + d1[2] ** 2:
                t1 = m1
            else:
                t0 = m0
        return 0.5 * (t0 + t1)

    def _sample(self, j: int) -> None:
        ts: list[float] = []
        speeds: list[float] = []
        n = SAMPLES_PER_SEGMENT
        prev_d1 = None
        for k in range(n + 1):
            t = k / n
            s, pt = self._speed_at(j + t)
            d1 = pt.d1
            if prev_d1 is not None and (
                prev_d1[0] * d1[0] + prev_d1[1] * d1[1] + prev_d1[2] * d1[2] < 0.0
            ):  # the direction reverses in between: a stop on the turning point
                ts.append(self._reversal(j, ts[-1], t))
                speeds.append(0.0)
            ts.append(t)
            speeds.append(s)
            prev_d1 = d1
        pos = self.spline.position
        offs = [0.0]
        last = pos(j + ts[0])
        for t in ts[1:]:
            c = pos(j + t)
            offs.append(offs[-1] + _dist(c, last))
            last = c
        two_a = 2.0 * self.a
        env = [0.0] * len(ts)
        best = math.inf
        for k in range(len(ts) - 1, -1, -1):  # suffix minima, relative to sample k
            e = speeds[k] * speeds[k]
            best = e if best == math.inf else min(e, best + two_a * (offs[k + 1] - offs[k]))
            env[k] = best
        self._segments.append((ts, offs, env, offs[-1]))

    def _segment(self, j: int):
        segs = self._segments
        while len(segs) <= j:
            self._sample(len(segs))
        return segs[j]

    def prepare(self, j: int) -> None:
        """Sample segment ``j`` now if it is the next one to sample (issue 13: the follower calls
        it when a waypoint completes a segment, so the tick entering the segment does not pay
        for it). Any other ``j`` is left to ``limit``: the cost stays one segment per call."""
        if j == len(self._segments):
            self._sample(j)

    def limit(self, gamma: float) -> float:
        """The braking limit (m/s) at ``gamma``; ``inf`` when nothing ahead binds."""
        gmax = self.spline.gamma_max
        if gmax <= 0.0:
            return 0.0
        i = min(int(gamma), int(math.ceil(gmax)) - 1)
        ts, offs, env, length = self._segment(i)
        two_a = 2.0 * self.a
        reach2 = self.v_des * self.v_des
        best, cur = _within_segment(ts, offs, env, length, gamma - i, two_a)
        dist = length - cur  # to the start of segment i + 1
        j = i + 1
        while two_a * dist < reach2 and two_a * dist < best:
            if j >= gmax:  # the end of the path: stop on it
                best = min(best, two_a * dist)
                break
            seg = self._segment(j)
            best = min(best, seg[2][0] + two_a * dist)
            dist += seg[3]
            j += 1
        return math.sqrt(best) if best < math.inf else math.inf

    def limit_cached(self, gamma: float) -> float:
        """``limit(gamma)`` with what depends only on the segment (its samples and the
        segments ahead within the braking reach) gathered once per segment and path length
        (issue 13): the same arithmetic in the same order, so the same value."""
        sp = self.spline
        n = len(sp._xs)
        if n < 4:
            return self.limit(gamma)
        i = min(int(gamma), n - 4)
        key = self._ahead_key
        if key is None or key[0] != i or key[1] != n or key[2] is not self._segments:
            key = self._gather(i, n)
        seg, ahead = key[3], key[4]
        ts, offs, env, length = seg
        two_a = 2.0 * self.a
        reach2 = self.v_des * self.v_des
        best, cur = _within_segment(ts, offs, env, length, gamma - i, two_a)
        dist = length - cur
        for e0, seg_len in ahead:
            if not (two_a * dist < reach2 and two_a * dist < best):
                break
            if e0 is None:  # the end of the path: stop on it
                best = min(best, two_a * dist)
                break
            best = min(best, e0 + two_a * dist)
            dist += seg_len
        return math.sqrt(best) if best < math.inf else math.inf

    def _gather(self, i: int, n: int) -> tuple:
        """Segment ``i``'s samples and ``(E_j, length_j)`` of the segments after it while
        their start is within the braking reach (``(None, 0)`` for the path's end)."""
        gmax = float(n - 3)
        two_a, reach2 = 2.0 * self.a, self.v_des * self.v_des
        seg = self._segment(i)
        ahead = []
        j, dist = i + 1, 0.0
        while two_a * dist < reach2:  # limit's walk reaches no further (dist only grows)
            if j >= gmax:
                ahead.append((None, 0.0))
                break
            sj = self._segment(j)
            ahead.append((sj[2][0], sj[3]))
            dist += sj[3]
            j += 1
        key = (i, n, self._segments, seg, tuple(ahead))
        self._ahead_key = key
        return key
