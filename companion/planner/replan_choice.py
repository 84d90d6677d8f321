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
step), **keep the spiral** (its next points, when the replan caught one) and **jump** to a point
of rings around the replan point (16 headings, 1, 2 and 4 swaths out) or to one of the best
far points (``candidates``). The spiral (else the climb) is kept unless a jump's rate beats it
by ``margin``; the climb is no option where the gradient is weak (``|grad h_res| w`` below
``weak`` times the best far residual). A spiral over covered ground sweeps little, so it is
dropped. A far peak competes only by what the first ``H`` metres toward it sweep: farther jumps
are the stop policy's business once the vehicle is there. Pure numerics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.planner.lead_in import turn_angle

__all__ = ["Replan", "CLIMB", "HORIZON_SWATHS", "turn_limited_path", "path_rates", "choose"]

HORIZON_SWATHS = 4.0  # the horizon H over which a replan's options are compared, in swaths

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


CLIMB = Replan(None, True)


def turn_limited_path(x, heading, target, max_turn: float, step: float, spacing: float) -> np.ndarray | None:
    """Waypoints from ``x`` (excluded) to ``target`` (included) that leave along ``heading`` and
    turn by at most ``max_turn`` rad per waypoint: ``step`` m waypoints turned toward the target
    (re-aimed at each) until it lies within ``max_turn``, then a straight line at most
    ``spacing`` m apart. None if the turn does not line up within a U-turn's waypoints (the
    target is inside the turning circle)."""
    p = np.asarray(x, dtype=float).copy()
    h = np.asarray(heading, dtype=float) / math.hypot(*heading)
    t = np.asarray(target, dtype=float)
    out = []
    for _ in range(int(math.ceil(math.pi / max_turn - 1e-9)) + 1):
        d = t - p
        if math.hypot(*d) < 1e-9 or turn_angle(h, d) <= max_turn * (1.0 + 1e-9):
            break
        a = max_turn if h[0] * d[1] - h[1] * d[0] >= 0 else -max_turn
        c, s = math.cos(a), math.sin(a)
        h = np.array([c * h[0] - s * h[1], s * h[0] + c * h[1]])
        p = p + step * h
        out.append(p.copy())
    else:
        return None
    d = t - p
    n = max(1, int(math.ceil(math.hypot(*d) / spacing - 1e-9)))
    out += [p + d * (k / n) for k in range(1, n + 1)]
    return np.array(out)


def path_rates(surface, x, paths: list[np.ndarray], swath: float, horizon: float) -> np.ndarray:
    """``rate(P)`` (module docstring, ``H = horizon``) of each non-empty path (waypoints after
    ``x``) on ``surface``: each segment sampled at the middles of pieces at most
    ``_SAMPLE_SPACING`` swaths long, at the middle of each half of the swath (all paths in one
    evaluation of the surface)."""
    x = np.asarray(x, dtype=float).reshape(2)
    counts = np.array([len(p) for p in paths], dtype=np.intp)
    ends = np.vstack([np.asarray(p, dtype=float).reshape(-1, 2) for p in paths])
    owner = np.repeat(np.arange(len(paths)), counts)
    starts = np.empty_like(ends)
    starts[1:] = ends[:-1]
    starts[np.cumsum(counts) - counts] = x  # every path leaves from x
    seg = ends - starts
    length = np.hypot(seg[:, 0], seg[:, 1])
    n = np.maximum(1, np.ceil(length / (_SAMPLE_SPACING * swath) - 1e-9).astype(np.intp))
    k = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(k.size) - np.repeat(np.cumsum(n) - n, n) + 0.5) / n[k]
    mid = starts[k] + seg[k] * frac[:, None]
    unit = seg[k] / np.maximum(length[k], 1e-12)[:, None]
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
    pts = np.concatenate([mid + (0.5 * swath * a) * normal for a in _ACROSS] + [ends[np.cumsum(counts) - 1]])
    vals = np.maximum(np.asarray(surface.value(pts), dtype=float), 0.0)
    m = k.size
    first = np.cumsum(counts) - counts
    arc = np.cumsum(length) - length  # path length flown before each segment
    arc -= np.repeat(arc[first], counts)
    along = arc[k] + frac * length[k]  # arc position of each sample on its path
    w = np.where(along < horizon, (length / n)[k], 0.0) * (swath / len(_ACROSS))
    own = np.tile(owner[k], len(_ACROSS))
    mass = np.bincount(own, weights=vals[: m * len(_ACROSS)] * np.tile(w, len(_ACROSS)), minlength=len(paths))
    total = np.bincount(owner, weights=length, minlength=len(paths))
    return (mass + np.maximum(horizon - total, 0.0) * swath * vals[m * len(_ACROSS):]) / horizon


def choose(surface, x, heading, *, swath: float, horizon: float, max_turn: float, step: float,
           spacing: float, climb_length: float, candidates: np.ndarray, h_best: float,
           spiral_ahead: np.ndarray | None = None, margin: float = 0.1, weak: float = 0.05) -> Replan:
    """The replan's choice (module docstring) at ``x`` flying along ``heading``: ``candidates``
    (n, 2) the map's candidate points (best first), ``h_best`` the best residual among them,
    ``spiral_ahead`` (m, 2) the next points of the spiral the replan caught (None: none)."""
    x = np.asarray(x, dtype=float)
    g = np.asarray(surface.gradient(x), dtype=float)
    gn = math.hypot(*g)
    ang = np.linspace(0.0, 2.0 * math.pi, _HEADINGS, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    targets = [x + swath * k * d for k in _RINGS for d in dirs] + list(np.asarray(candidates).reshape(-1, 2)[:_TOP_CANDIDATES])
    b = surface.bounds
    jumps = []
    for t in targets:
        t = np.array([min(max(t[0], b[0]), b[1]), min(max(t[1], b[2]), b[3])])
        if math.hypot(*(t - x)) < 0.5 * spacing:
            continue
        path = turn_limited_path(x, heading, t, max_turn, step, spacing)
        if path is not None:
            jumps.append(path)
    keep = []  # the options that are not a jump: the spiral, the climb
    if spiral_ahead is not None and len(spiral_ahead):
        keep.append(("spiral", np.asarray(spiral_ahead, dtype=float)))
    if gn * swath > weak * h_best and gn > 0:
        climb = turn_limited_path(x, heading, x + climb_length * g / gn, max_turn, step, spacing)
        if climb is not None:
            keep.append(("climb", climb))
    if not jumps:
        return CLIMB
    rates = path_rates(surface, x, [p for _, p in keep] + jumps, swath, horizon)
    best = int(np.argmax(rates[len(keep):]))
    best_jump = rates[len(keep) + best]
    for k, (kind, _) in enumerate(keep):
        if rates[k] >= (1.0 - margin) * best_jump:
            return Replan(None, kind == "spiral")
    return Replan(jumps[best], False)
