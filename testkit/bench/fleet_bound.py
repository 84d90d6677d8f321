"""What any allocation could reach from the fleet's start (issue 18, third pass): the bounds
``companion bench fleet`` prints beside the fleet's figures. Pure: numpy in/out.

* ``mass_rate_bound``: a true lower bound on the time to a score, for any allocation: by time
  ``t`` the ``k`` members have swept at most ``k (2 r' v t + pi r'^2)`` square metres (``r'`` the
  sensor radius plus the raster's anti-aliased rim), all within ``v t + r'`` of a start, so the
  score is at most the mass of the richest cells of that area within reach.
* ``split_bound``: the best contiguous ``k``-member split of the single vehicle's own path (an
  allocation that reaches the score: each piece flown from its member's start).
* ``greedy_plans``: a multi-member oracle with full knowledge: the single vehicle's path (a
  longer one) cut into *chunks* of about ``chunk_m`` metres; each chunk's worth
is the map mass its footprint (radius ``r``) adds to the chunks before it along that path
(``chunk_gains``, on a grid of ``r / 2``). ``sequential_greedy`` shares them out (our choice: a
sequential greedy over marginal gain per metre flown, transit included, the classic
approximation of the multi-vehicle orienteering allocation, as in CBBA's greedy build): the
member that is free first (least metres committed) takes the free chunk with the best
``gain / (transit + chunk length)``, entered from its nearer end, until the chunks are gone.
``split_bound``: the shortest time for which ``k`` members, from their starts, cover a path
cut in contiguous pieces (binary search; each piece flown forward by the unused member nearest
its start). ``time_to_score``: when the union of polylines flown at ``v`` first reaches a score.
Tried as the fleet's own allocation (every member computing the same shares from the published
starts) and dropped: the README's "Fleet" section has the figures.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["path_length", "cut_path", "chunk_gains", "sequential_greedy", "split_bound", "densify",
           "first_time", "mass_rate_bound", "reach_bound", "rich_lanes", "lane_greedy", "greedy_plans", "time_to_score"]


def path_length(path) -> float:
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


def densify(a, b, step: float) -> list[np.ndarray]:
    """Points from ``a`` (excluded) to ``b`` (included) at most ``step`` apart."""
    a, b = np.asarray(a, dtype=float).reshape(2), np.asarray(b, dtype=float).reshape(2)
    n = max(1, int(math.ceil(math.hypot(*(b - a)) / step - 1e-9))) if step > 0 else 1
    return [a + (b - a) * (k / n) for k in range(1, n + 1)]


def cut_path(path, chunk_m: float) -> list[np.ndarray]:
    """``path`` (n, 2) cut at its vertices into consecutive chunks of at least ``chunk_m``
    metres (the last may be shorter); each chunk starts where the one before ends."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    chunks, cur, acc = [], [p[0]], 0.0
    for q in p[1:]:
        acc += math.hypot(*(q - cur[-1]))
        cur.append(q)
        if acc >= chunk_m:
            chunks.append(np.array(cur))
            cur, acc = [q], 0.0
    if len(cur) > 1:
        chunks.append(np.array(cur))
    return chunks


def chunk_gains(umap, radius: float, chunks) -> np.ndarray:
    """Per chunk, the map mass (value x area on a grid of ``radius / 2``) within ``radius`` of
    its polyline and of none of the chunks before it."""
    b = umap.bounds
    h = 0.5 * radius
    n = np.arange(b[0] + 0.5 * h, b[1], h)
    e = np.arange(b[2] + 0.5 * h, b[3], h)
    grid = np.stack(np.meshgrid(n, e, indexing="ij"), -1).reshape(-1, 2)
    val = np.asarray(umap.value(grid), dtype=float) * h * h
    seen = np.zeros(len(grid), dtype=bool)
    out = []
    for c in chunks:
        pts = np.concatenate([c[:1]] + [np.array(densify(a, q, 0.25 * radius)) for a, q in zip(c[:-1], c[1:])])
        lo, hi = pts.min(axis=0) - radius, pts.max(axis=0) + radius
        box = np.nonzero(np.all((grid >= lo) & (grid <= hi), axis=1) & ~seen)[0]
        hit = np.zeros(len(box), dtype=bool)
        for k in range(0, len(pts), 64):
            d2 = np.sum((grid[box][:, None, :] - pts[None, k:k + 64, :]) ** 2, axis=-1)
            hit |= np.any(d2 <= radius * radius, axis=1)
        seen[box[hit]] = True
        out.append(float(val[box[hit]].sum()))
    return np.asarray(out, dtype=float)


def sequential_greedy(chunks, gains, starts) -> list[list[np.ndarray]]:
    """Per member (the order of ``starts`` (k, 2)), the chunks it flies, in order, each as its
    waypoints in the direction flown (module docstring). Ties go to the lower index."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    k = len(starts)
    pos = [s.copy() for s in starts]
    used = np.zeros(k)
    plans: list[list[np.ndarray]] = [[] for _ in range(k)]
    free = [j for j in range(len(chunks)) if gains[j] > 0]
    lengths = [path_length(c) for c in chunks]
    while free and k:
        m = int(np.argmin(used))
        best, best_rate, best_rev = None, -math.inf, False
        for j in free:
            c = chunks[j]
            d0, d1 = math.hypot(*(c[0] - pos[m])), math.hypot(*(c[-1] - pos[m]))
            rev = d1 < d0
            rate = gains[j] / (min(d0, d1) + lengths[j] + 1e-9)
            if rate > best_rate:
                best, best_rate, best_rev = j, rate, rev
        c = chunks[best][::-1] if best_rev else chunks[best]
        used[m] += math.hypot(*(c[0] - pos[m])) + lengths[best]
        pos[m] = c[-1].copy()
        plans[m].append(c)
        free.remove(best)
    return plans


def split_bound(path, starts, tol_m: float = 0.05) -> float:
    """The least metres ``tau`` such that the members at ``starts`` (k, 2) fly all of ``path``
    (n, 2) in contiguous pieces, each member its transit to its piece plus the piece, within
    ``tau`` (module docstring)."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    L = float(s[-1])

    def at(a: float) -> np.ndarray:
        i = min(int(np.searchsorted(s, a, side="right")) - 1, len(p) - 2) if len(p) > 1 else 0
        if len(p) < 2 or s[i + 1] <= s[i]:
            return p[max(i, 0)]
        return p[i] + (p[i + 1] - p[i]) * ((a - s[i]) / (s[i + 1] - s[i]))

    def feasible(tau: float) -> bool:
        a, left = 0.0, list(range(len(starts)))
        while a < L - 1e-9:
            if not left:
                return False
            x = at(a)
            m = min(left, key=lambda j: math.hypot(*(starts[j] - x)))
            reach = tau - math.hypot(*(starts[m] - x))
            if reach <= 1e-9:
                return False
            left.remove(m)
            a += reach
        return True

    lo = 0.0
    hi = L + float(np.max(np.hypot(*(starts - p[0]).T), initial=0.0)) + 1.0
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi



def first_time(best, score: float, t_max: float) -> float:
    """The least t in [0, t_max] with ``best(t) >= score`` (``best`` non-decreasing), to 0.1 % of
    ``t_max`` by bisection; inf when even ``best(t_max)`` falls short."""
    if best(t_max) < score:
        return math.inf
    lo, hi = 0.0, float(t_max)
    while hi - lo > 1e-3 * t_max:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if best(mid) >= score else (mid, hi)
    return hi


def _cells_from_starts(raster, starts) -> tuple[int, float, np.ndarray]:
    """(members k, the swept radius r' = r plus the raster's rim, each cell's distance to the
    nearest start) for the bounds below."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 2)
    nn, ee = np.meshgrid(raster.north, raster.east, indexing="ij")
    cells = np.stack([nn.ravel(), ee.ravel()], -1)
    near = np.min(np.hypot(cells[:, None, 0] - starts[None, :, 0], cells[:, None, 1] - starts[None, :, 1]), axis=1)
    return len(starts), float(raster.radius) + math.sqrt(raster.cell_area), near


def mass_rate_bound(raster, starts, v: float, score: float, t_max: float) -> float:
    """The least time (s) at which any ``len(starts)`` members flying at ``v`` from ``starts``
    could score ``score`` on ``raster`` (a fresh ``CoverageRaster``; module docstring), or
    ``inf`` beyond ``t_max``."""
    k, r, near = _cells_from_starts(raster, starts)
    mass = raster.mass.ravel() / raster.total_mass

    def best(t: float) -> float:
        m = np.sort(mass[near <= v * t + r])[::-1]
        n_cells = k * (2.0 * r * v * t + math.pi * r * r) / raster.cell_area
        whole = int(min(len(m), math.floor(n_cells)))
        return float(m[:whole].sum() + (m[whole] * (n_cells - whole) if whole < len(m) else 0.0))

    return first_time(best, score, t_max)


def greedy_plans(umap, radius: float, path, starts, chunk_m: float = 3.0) -> list[np.ndarray]:
    """The oracle's polylines (module docstring): ``path`` cut in ``chunk_m`` chunks shared out
    by ``sequential_greedy``; per member its start, then its chunks (transits straight)."""
    chunks = cut_path(path, chunk_m)
    plans = sequential_greedy(chunks, chunk_gains(umap, radius, chunks), starts)
    out = []
    for s, pl in zip(np.asarray(starts, dtype=float).reshape(-1, 2), plans):
        pts = [s]
        for c in pl:
            for q in c:
                pts += densify(pts[-1], q, 0.5)
        out.append(np.array(pts))
    return out


def time_to_score(make_raster, polylines, v: float, score: float, t_max: float, dt: float = 0.5) -> float:
    """The first time (s, on a grid of ``dt``) the union of ``polylines`` (each flown from its
    first point at ``v``) scores ``score`` on a fresh ``make_raster()``; ``inf`` after ``t_max``."""
    cum = [np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))]) for p in polylines]
    raster = make_raster()
    done = [0] * len(polylines)
    for t in np.arange(dt, t_max + 1e-9, dt):
        for j, (p, s) in enumerate(zip(polylines, cum)):
            k = int(np.searchsorted(s, v * t, side="right"))  # the points flown by t
            if k > done[j] and k >= 2:
                raster.stamp_path(p[max(done[j] - 1, 0):k])
                done[j] = k
        if raster.covered_fraction() >= score - 1e-12:
            return float(t)
    return math.inf


def reach_bound(raster, starts, v: float, score: float, t_max: float, step_s: float = 0.5) -> float:
    """A tighter true lower bound than ``mass_rate_bound`` (the path's continuity from the
    start): a cell more than ``v tau + r'`` from every start cannot be swept before ``tau``, and
    from ``tau`` to ``t`` the ``k`` members sweep at most ``k (2 r' v (t - tau) + pi r'^2)``
    square metres; so the cells swept by ``t`` whose reach time (``(d - r') / v``) is at least
    ``tau`` fit in that area, for every ``tau``. Cells are equal-area items under nested
    (suffix) capacities, a laminar matroid: the richest feasible set is taken greedily, from the
    latest reach time down, keeping the richest ``capacity(tau)`` cells of the pool at each
    ``tau`` (the cell at the margin whole). The least ``t`` (s) at which that set scores ``score``,
    or ``inf`` beyond ``t_max``."""
    k, r, near = _cells_from_starts(raster, starts)
    reach = np.maximum(near - r, 0.0) / v
    mass = raster.mass.ravel() / raster.total_mass

    def best(t: float) -> float:
        ok = reach <= t
        m, rho = mass[ok], reach[ok]
        edges = np.arange(0.0, t + step_s, step_s)
        bin_of = np.minimum((rho // step_s).astype(int), len(edges) - 1)
        order = np.argsort(-bin_of, kind="stable")
        m, bin_of = m[order], bin_of[order]
        pool = np.zeros(0)
        upto = 0  # the cells of the bins after j are in the pool (or were dropped from it)
        for j in range(len(edges) - 1, -1, -1):
            new = int(np.searchsorted(-bin_of, -j, side="right"))
            pool = np.concatenate([pool, m[upto:new]])
            upto = new
            tau = edges[j]  # every cell of bin j has a reach time >= tau
            cap = k * (2.0 * r * v * max(t - tau, 0.0) + math.pi * r * r) / raster.cell_area
            whole = int(math.ceil(cap))  # a whole cell at the margin: the score only over-estimated
            if len(pool) > whole:
                pool = -np.partition(-pool, whole - 1)[:whole]
        return float(pool.sum())

    return first_time(best, score, t_max)


def rich_lanes(umap, radius: float, threshold: float, axis: int = 1, overlap: float = 0.9) -> np.ndarray:
    """A serpentine lawnmower over the map's cells of value at least ``threshold``: lanes
    ``2 radius overlap`` apart along ``axis`` (1: east-west lanes), each flown only through its
    runs of such cells, lane after lane, joined straight (the rich region's own raster). (n, 2)."""
    b = umap.bounds
    lo, hi = (b[0], b[1]) if axis == 1 else (b[2], b[3])
    along = (b[2], b[3]) if axis == 1 else (b[0], b[1])
    step = 2.0 * radius * overlap
    s = np.arange(along[0], along[1] + 1e-9, 0.2)
    pts = []
    for k, c in enumerate(np.arange(lo + 0.5 * step, hi, step)):
        xy = np.stack([np.full(len(s), c), s], -1) if axis == 1 else np.stack([s, np.full(len(s), c)], -1)
        on = np.asarray(umap.value(xy), dtype=float) >= threshold
        if not on.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
        runs = [xy[a:z] for a, z in zip(edges[::2], edges[1::2])]
        if k % 2:
            runs = [r[::-1] for r in runs[::-1]]
        pts += [r[[0, -1]] if len(r) > 1 else r for r in runs]
    return np.concatenate(pts) if pts else np.zeros((0, 2))


def lane_greedy(make_raster, umap, radius: float, starts, v: float, score: float, t_max: float,
                quantiles=(0.1, 0.2, 0.3), chunk_m: float = 3.0) -> tuple[float, float, int]:
    """A region allocation with full knowledge and no separation (issue 18, fourth pass): the
    serpentine lawnmower over the map's richest cells (``rich_lanes``: the cells above the value
    of the top ``q`` share of the raster's cells, for each ``q`` of ``quantiles`` and both lane
    directions) shared out by ``greedy_plans`` in chunks of ``chunk_m`` (the members sweep
    different parts of one wide peak at once); the least time (s) any of them scores
    ``score``, with its ``q`` and lane axis; time ``inf`` if none within ``t_max``."""
    dens = np.sort(make_raster().density.ravel())[::-1]
    best = (math.inf, math.nan, 0)
    for q in quantiles:
        th = float(dens[min(int(q * len(dens)), len(dens) - 1)])
        for axis in (0, 1):
            path = rich_lanes(umap, radius, th, axis)
            if len(path) < 2:
                continue
            t = time_to_score(make_raster, greedy_plans(umap, radius, path, starts, chunk_m), v, score,
                              min(t_max, best[0]))
            if t < best[0]:
                best = (t, q, axis)
    return best
