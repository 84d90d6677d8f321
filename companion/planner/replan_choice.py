"""Issue 12: right after a replan, climb from here or head elsewhere, by residual mass per metre.

A new map often puts its mass away from where the vehicle is: a climb from the replan point
then starts on a weak slope, and the first metres of the new plan sweep little. So at a replan
(coverage mode) the options are scored by the **residual mass reachable per metre** over the
next ``H`` metres (``H = HORIZON_SWATHS`` swaths): for a path ``P`` from the replan point (its
waypoints, turn-limited as the lead-in is),

    rate(P) = (M_H(P) + max(H - |P|, 0) w h_res(end)) / H

where ``M_H(P)`` is the residual mass under the swath (``w`` wide) of the first ``H`` metres of
``P`` (sampled; self-overlap not subtracted), ``|P|`` its length, and the second term the rest
of the horizon flown at the end's residual (a short path's end is where the next climb starts).
The options: **climb** (a straight path up the residual's gradient, as long as an optimizer
step), **keep the spiral** (its next points, when the replan caught one), **jump** to a point
of rings around the replan point (16 headings, 1, 2 and 4 swaths out) or to one of the best
far points (``candidates``), and the policy's **sequences** (named paths built step by step
over the residual, ``replan_strategies``: the coverage policy's greedy sequence), which compete
as the jumps do and are flown the same way: then a fresh climb at their end. The window an option is judged on lasts until the next update,
which is unknown, so each option is scored at the horizons ``H/2`` and ``H``
(``HORIZON_FRACTIONS``) by its rate's share of the best option's at that horizon, and keeps its
worst share (a robust best: an option strong only if the window is long, or only if it is short,
loses to one good at both). The spiral (else the climb) is kept unless a jump's share beats it
by ``margin`` (default 0: the best wins, ties to the spiral, then the climb); the climb is no
option where the gradient is weak (``|grad h_res| w`` below ``weak`` times the best far
residual). A spiral over covered ground sweeps little, so it is dropped. A far peak competes only by what the first ``H`` metres toward it sweep: farther jumps
are the stop policy's business once the vehicle is there. Pure numerics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.planner.lead_in import LeadIn

__all__ = ["Replan", "CLIMB", "HORIZON_SWATHS", "turn_limited_path", "lead_in_points", "turn_limited_paths", "path_rates", "choose"]

HORIZON_SWATHS = 4.0  # the horizon H over which a replan's options are compared, in swaths
HORIZON_FRACTIONS = (0.5, 1.0)  # the horizons scored, as shares of H (the robust best wins)

_HEADINGS = 16
_RINGS = (1.0, 2.0, 4.0)  # ring radii, in swaths
_SAMPLE_SPACING = 0.5  # samples along a path at most this many swaths apart
_ACROSS = (-0.5, 0.5)  # sample offsets across the swath, in half-swaths (the middle of each half)
_TOP_CANDIDATES = 8


@dataclass(frozen=True)
class Replan:
    """What to fly after a replan: ``path`` (k, 2) waypoints, then climb afresh from its last
    point (a jump), or None: climb from the replan point (the spiral is kept if ``keep_spiral``)."""

    path: np.ndarray | None
    keep_spiral: bool
    kind: str = "climb"  # which option won: climb, spiral, jump or a sequence's name


CLIMB = Replan(None, True)


def turn_limited_path(x, heading, target, max_turn: float, step: float, spacing: float) -> np.ndarray | None:
    """Waypoints from ``x`` (excluded) to ``target`` (included) that leave along ``heading`` and
    turn by at most ``max_turn`` rad per waypoint: ``step`` m waypoints turned toward the target
    (re-aimed at each) until it lies within ``max_turn``, then a straight line at most
    ``spacing`` m apart. None if the turn does not line up within a U-turn's waypoints
    (``ceil(pi / max_turn) + 1``: the target is inside the turning circle)."""
    pts, counts = turn_limited_paths(x, heading, np.asarray(target, dtype=float).reshape(1, 2), max_turn, step, spacing)
    return pts if counts[0] else None


def lead_in_points(x, heading, target, max_turn: float, step: float) -> np.ndarray:
    """The turned waypoints (k, 2; none if ``target`` is within ``max_turn`` of ``heading``)
    from ``x`` toward ``target``: those of ``turn_limited_path`` before it lines up, or when the
    target is inside the turning circle those of a ``lead_in.LeadIn`` (goal heading fixed)."""
    x, t = np.asarray(x, dtype=float).reshape(2), np.asarray(target, dtype=float).reshape(2)
    path = turn_limited_path(x, heading, t, max_turn, step, step)
    pts, last, h = [], x, np.asarray(heading, dtype=float) / math.hypot(*heading)
    if path is None:
        lead = LeadIn(h, max_turn, step)
        while (w := lead.propose(last, t)) is not None:
            lead.flew(last, w)
            pts.append(w)
            last = w
        return np.array(pts).reshape(-1, 2)
    for w in path:
        d, nd = t - last, math.hypot(*(t - last))
        if nd < 1e-9 or float(h @ d) >= math.cos(max_turn * (1.0 + 1e-9)) * nd:
            break
        pts.append(w)
        h, last = (w - last) / max(math.hypot(*(w - last)), 1e-12), w
    return np.array(pts).reshape(-1, 2)


def turn_limited_paths(x, heading, targets, max_turn: float, step: float, spacing: float):
    """``turn_limited_path`` to each of ``targets`` (n, 2) at once: ``(points (m, 2), counts
    (n,))``, the waypoints of path k being the ``counts[k]`` rows after those of the paths
    before it (0 rows: that target cannot be lined up with)."""
    x = np.asarray(x, dtype=float).reshape(2)
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    n = len(t)
    p = np.repeat(x[None, :], n, axis=0)
    h = np.repeat((np.asarray(heading, dtype=float) / math.hypot(*heading))[None, :], n, axis=0)
    limit = math.cos(max_turn * (1.0 + 1e-9))
    c, s = math.cos(max_turn), math.sin(max_turn)

    def off_line(p, h):  # the target lies more than max_turn off the heading
        d = t - p
        nd = np.hypot(d[:, 0], d[:, 1])
        return (nd >= 1e-9) & ((h * d).sum(axis=1) < limit * nd)

    turning = np.ones(n, dtype=bool)
    turned = []  # per turn: the positions and who turned (once lined up, a path never turns again)
    for _ in range(int(math.ceil(math.pi / max_turn - 1e-9)) + 1):
        turning &= off_line(p, h)
        if not turning.any():
            break
        d = t - p
        side = np.where(h[:, 0] * d[:, 1] - h[:, 1] * d[:, 0] >= 0, 1.0, -1.0)
        hn = np.stack([c * h[:, 0] - side * s * h[:, 1], side * s * h[:, 0] + c * h[:, 1]], axis=1)
        h = np.where(turning[:, None], hn, h)
        p = np.where(turning[:, None], p + step * h, p)
        turned.append((p.copy(), turning.copy()))
    ok = ~off_line(p, h)
    d = t - p
    k_line = np.where(ok, np.maximum(1, np.ceil(np.hypot(d[:, 0], d[:, 1]) / spacing - 1e-9).astype(np.intp)), 0)
    k_turn = np.sum([who for _, who in turned], axis=0, dtype=np.intp) if turned else np.zeros(n, dtype=np.intp)
    counts = np.where(ok, k_turn + k_line, 0)
    start = np.cumsum(counts) - counts
    pts = np.empty((int(counts.sum()), 2))
    for j, (pos, who) in enumerate(turned):  # the j-th turned waypoint of each path turned > j times
        sel = who & ok
        pts[start[sel] + j] = pos[sel]
    owner = np.repeat(np.arange(n), k_line)
    j = np.arange(owner.size) - np.repeat(np.cumsum(k_line) - k_line, k_line)
    pts[start[owner] + k_turn[owner] + j] = p[owner] + d[owner] * ((j + 1) / np.maximum(k_line[owner], 1))[:, None]
    return pts, counts


def path_rates(surface, x, paths: list[np.ndarray], swath: float, horizon: float) -> np.ndarray:
    """``rate(P)`` (module docstring, ``H = horizon``) of each non-empty path (waypoints after
    ``x``) on ``surface``: each segment sampled at the middles of pieces at most
    ``_SAMPLE_SPACING`` swaths long, at the middle of each half of the swath (all paths in one
    evaluation of the surface)."""
    counts = np.array([len(p) for p in paths], dtype=np.intp)
    return _rates(surface, x, np.vstack([np.asarray(p, dtype=float).reshape(-1, 2) for p in paths]), counts, swath, horizon)


def _rates(surface, x, ends: np.ndarray, counts: np.ndarray, swath: float, horizon) -> np.ndarray:
    """``path_rates`` of paths given as ``turn_limited_paths`` gives them (every count > 0);
    only the samples within the horizon are evaluated. ``horizon`` a number: (n,) rates; a
    sequence of horizons: (len, n), one row per horizon (one evaluation of the surface)."""
    hs = np.atleast_1d(np.asarray(horizon, dtype=float))
    x = np.asarray(x, dtype=float).reshape(2)
    owner = np.repeat(np.arange(len(counts)), counts)
    first = np.cumsum(counts) - counts
    starts = np.empty_like(ends)
    starts[1:] = ends[:-1]
    starts[first] = x  # every path leaves from x
    seg = ends - starts
    length = np.hypot(seg[:, 0], seg[:, 1])
    arc = np.cumsum(length) - length  # path length flown before each segment
    arc -= np.repeat(arc[first], counts)
    n = np.maximum(1, np.ceil(length / (_SAMPLE_SPACING * swath) - 1e-9).astype(np.intp))
    k = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(k.size) - np.repeat(np.cumsum(n) - n, n) + 0.5) / n[k]
    at = arc[k] + frac * length[k]  # the sample's arc position on its path
    inside = at < hs.max()
    k, frac, at = k[inside], frac[inside], at[inside]
    mid = starts[k] + seg[k] * frac[:, None]
    unit = seg[k] / np.maximum(length[k], 1e-12)[:, None]
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
    pts = np.concatenate([mid + (0.5 * swath * a) * normal for a in _ACROSS] + [ends[np.cumsum(counts) - 1]])
    vals = np.maximum(np.asarray(surface.value(pts), dtype=float), 0.0)
    m = k.size * len(_ACROSS)
    w = np.tile((length / n)[k] * (swath / len(_ACROSS)), len(_ACROSS))
    who, when, mv = np.tile(owner[k], len(_ACROSS)), np.tile(at, len(_ACROSS)), vals[:m] * w
    total = np.bincount(owner, weights=length, minlength=len(counts))
    out = np.stack([(np.bincount(who, weights=np.where(when < h, mv, 0.0), minlength=len(counts))
                     + np.maximum(h - total, 0.0) * swath * vals[m:]) / h for h in hs])
    return out if np.ndim(horizon) else out[0]


def choose(surface, x, heading, *, swath: float, horizon: float, max_turn: float, step: float,
           spacing: float, climb_length: float, candidates: np.ndarray, h_best: float,
           spiral_ahead: np.ndarray | None = None, margin: float = 0.0, weak: float = 0.05,
           sequences: dict | None = None) -> Replan:
    """The replan's choice (module docstring) at ``x`` flying along ``heading``: ``candidates``
    (n, 2) the map's candidate points (best first), ``h_best`` the best residual among them,
    ``spiral_ahead`` (m, 2) the next points of the spiral the replan caught (None: none),
    ``sequences`` more paths by name (each (k, 2) waypoints after ``x``, turn-limited already;
    None or empty ones are skipped) competing as the jumps do (``replan_strategies``)."""
    x = np.asarray(x, dtype=float).reshape(2)
    g = np.asarray(surface.gradient(x), dtype=float)
    gn = math.hypot(*g)
    ang = np.linspace(0.0, 2.0 * math.pi, _HEADINGS, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    rings = (x + swath * np.asarray(_RINGS)[:, None, None] * dirs[None, :, :]).reshape(-1, 2)
    b = surface.bounds
    targets = np.vstack([rings, np.asarray(candidates, dtype=float).reshape(-1, 2)[:_TOP_CANDIDATES]])
    targets = np.stack([np.clip(targets[:, 0], b[0], b[1]), np.clip(targets[:, 1], b[2], b[3])], axis=1)
    targets = targets[np.hypot(*(targets - x).T) >= 0.5 * spacing]
    climbs = gn > 0 and gn * swath > weak * h_best  # a weak gradient is no climb
    if climbs:
        targets = np.vstack([x + climb_length * g / gn, targets])
    pts, counts = turn_limited_paths(x, heading, targets, max_turn, step, spacing)
    kinds = ["climb"] * int(climbs) + ["jump"] * (len(targets) - int(climbs))
    keep = counts > 0
    kinds = [k for k, ok in zip(kinds, keep) if ok]
    counts = counts[keep]
    if spiral_ahead is not None and len(spiral_ahead):
        ahead = np.asarray(spiral_ahead, dtype=float).reshape(-1, 2)
        pts, counts, kinds = np.vstack([ahead, pts]), np.concatenate([[len(ahead)], counts]), ["spiral"] + kinds
    more = {k: np.asarray(q, dtype=float).reshape(-1, 2) for k, q in (sequences or {}).items() if q is not None and len(q)}
    if more:
        pts, counts = np.vstack([pts, *more.values()]), np.concatenate([counts, [len(q) for q in more.values()]])
        kinds = kinds + list(more)
    jumps = [i for i, k in enumerate(kinds) if k not in ("spiral", "climb")]
    if not jumps:
        return CLIMB
    rates = _rates(surface, x, pts, counts, swath, horizon * np.asarray(HORIZON_FRACTIONS))
    # robust over the horizons: each option's worst share of the best option at each horizon
    rates = (rates / np.maximum(rates.max(axis=1, keepdims=True), 1e-300)).min(axis=0)
    best = max(jumps, key=lambda i: rates[i])
    for i, kind in enumerate(kinds):  # the spiral first, then the climb
        if kind in ("spiral", "climb") and rates[i] >= (1.0 - margin) * rates[best]:
            return Replan(None, kind == "spiral", kind)
    start = int(np.sum(counts[:best]))
    return Replan(pts[start : start + counts[best]].copy(), False, kinds[best])
