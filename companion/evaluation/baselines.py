"""Baseline coverage paths flown over the same map, from the same start, at the same speed.

Each baseline returns the positions of a path of (north, east) metres sampled every
``spacing`` metres along it (the first is the start), and stops at the path-length
``budget`` (m). ``radius`` is the sensor: a ``companion.sensor.Footprint`` or a number r (the
disc of radius r m); lanes are the footprint's ``swath`` apart (``2 r``). Since all of them
fly at one constant speed, arc length is time times speed, and a prefix of a path is that baseline flown with the smaller budget (they are causal).

* ``lawnmower``: boustrophedon over the bounds, lanes a swath (``2 r``) apart, from the pattern corner
  nearest the start (the transit from the start is part of the path and of its length).
* ``greedy``: always head for the highest-valued uncovered cell within ``reach`` metres of
  the current position; when none is left there, for the highest uncovered cell anywhere.
  A cell is covered once its centre is within half a swath (r) of the path flown so far.
* ``ergodic``: Spectral Multiscale Coverage (Mathew & Mezić 2011), a first-order agent at
  constant speed steered by the gradient of the cosine-basis ergodic metric.
* ``random_walk``: a constant-speed random walk (a floor for tests, not a real baseline).

``greedy`` and ``ergodic`` take a ``prior`` path (issue 12): the part of the flight already
flown before the baseline starts (earlier maps' coverage carried, the committed path after an
update). Its footprint is covered before the baseline's first step: greedy never heads for it,
and ergodic spreads its time over the residual (the map's mass outside that footprint).
Both also take a ``heading`` and ``max_turn`` (rad; ``step`` m, the waypoint spacing): flown by
the vehicle from the end of a committed path, the baseline leaves along ``heading`` and its
first waypoints turn by at most ``max_turn`` each, as the plan's own lead-in does
(``companion.planner.replan_choice.lead_in_points``) until lined up; from there it is free.

Pure numpy, deterministic given the arguments (and the ``rng`` of the random walk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.evaluation.metrics import CoverageRaster, densify_polyline, polyline_length, truncate_polyline
from companion.planner.replan_choice import lead_in_points
from companion.planner.smc_basis import smc_coefficients
from companion.sensor import Footprint, as_footprint

__all__ = ["lawnmower", "lawnmower_length", "greedy", "ergodic", "ergodic_run", "ErgodicRun", "random_walk"]

DEFAULT_SPACING = 0.1  # m between returned samples


def _start(start) -> np.ndarray:
    p = np.asarray(start, dtype=float).reshape(-1)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"start must be a finite (north, east) pair, got {start!r}")
    return p


def _check(radius, spacing: float, budget: float | None) -> Footprint:
    """The footprint of ``radius`` (a number: a disc); refuses bad spacings and budgets."""
    if isinstance(radius, (int, float)) and not radius > 0:
        raise ValueError(f"sensor radius must be positive, got {radius}")
    fp = as_footprint(radius)
    if not spacing > 0:
        raise ValueError(f"sample spacing must be positive, got {spacing}")
    if budget is not None and not budget >= 0:
        raise ValueError(f"path-length budget must be >= 0 m, got {budget}")
    return fp


def _lanes(lo: float, hi: float, swath: float) -> np.ndarray:
    """Lane offsets ``lo + w/2, lo + 3w/2, ...`` (a swath ``w`` apart); the last one no further
    than ``hi - w/2``."""
    width = hi - lo
    half = 0.5 * swath
    if width <= swath:
        return np.array([0.5 * (lo + hi)])
    n = int(math.ceil(width / swath - 1e-9))
    lanes = lo + half + swath * np.arange(n)
    lanes[-1] = min(lanes[-1], hi - half)
    return lanes


def _lawnmower_vertices(bounds, start, swath: float) -> np.ndarray:
    """Vertices of the full pattern, the start first. Lanes run along the longer side."""
    b = [float(v) for v in bounds]
    p = _start(start)
    along_north = (b[1] - b[0]) >= (b[3] - b[2])
    # axis 0 of the pattern = lane direction, axis 1 = across lanes
    a_lo, a_hi, c_lo, c_hi = (b[0], b[1], b[2], b[3]) if along_north else (b[2], b[3], b[0], b[1])
    lanes = _lanes(c_lo, c_hi, swath)
    # Lanes run edge to edge: were they to stop r short of it, the disc would leave a scallop
    # at the edge between two lanes that no turn joins (1-2 % of the area on a 20-30 m map).
    a0, a1 = a_lo, a_hi
    best = None
    for flip_c in (False, True):
        cs = lanes[::-1] if flip_c else lanes
        for flip_a in (False, True):
            ends = (a1, a0) if flip_a else (a0, a1)
            verts = []
            for k, c in enumerate(cs):
                e0, e1 = ends if k % 2 == 0 else ends[::-1]
                verts += [(e0, c), (e1, c)]
            v = np.array(verts)
            if not along_north:
                v = v[:, ::-1]
            d = float(np.hypot(*(v[0] - p)))
            if best is None or d < best[0]:
                best = (d, v)
    return np.vstack([p[None, :], best[1]])


def lawnmower_length(bounds, start, radius: float | Footprint) -> float:
    """Length (m) of the full-coverage lawnmower from ``start``, transit included."""
    return polyline_length(_lawnmower_vertices(bounds, start, as_footprint(radius).swath))


def lawnmower(
    bounds, start, radius: float | Footprint, budget: float | None = None, spacing: float = DEFAULT_SPACING
) -> np.ndarray:
    """Boustrophedon over ``bounds`` (north_min, north_max, east_min, east_max): lanes a swath
    (``2 r``) apart along the longer side, the outer ones half a swath in from the edges, each running edge to
    edge, entered at the pattern corner nearest ``start`` after a straight transit from it.
    ``budget`` (m) truncates the path; None flies all of it. Returns (M, 2) positions at
    most ``spacing`` m apart (exactly, along each straight piece), corners included, so the
    polyline's length is the distance flown."""
    fp = _check(radius, spacing, budget)
    verts = _lawnmower_vertices(bounds, start, fp.swath)
    if budget is not None:
        verts = truncate_polyline(verts, budget)
    return densify_polyline(verts, spacing)


def _turn(heading, max_turn: float | None, step: float) -> np.ndarray | None:
    """The unit ``heading`` of a turn-limited start (None: no limit); refuses bad limits."""
    if heading is None and max_turn is None:
        return None
    h = np.asarray(heading, dtype=float).reshape(-1) if heading is not None else np.zeros(0)
    if h.shape != (2,) or not np.all(np.isfinite(h)) or not math.hypot(*h) > 0:
        raise ValueError(f"a turn limit needs a finite non-zero (north, east) heading, got {heading!r}")
    if max_turn is None or not 0 < max_turn <= math.pi or not step > 0:
        raise ValueError(f"need 0 < max_turn <= pi and step > 0, got {max_turn!r}, {step!r}")
    return h / math.hypot(*h)


def _raster(umap, fp: Footprint, cell: float | None, prior) -> CoverageRaster:
    """The coverage raster of ``umap`` with the footprint of the ``prior`` path already stamped."""
    raster = CoverageRaster(umap, fp, cell)
    if prior is not None and len(np.asarray(prior, dtype=float).reshape(-1, 2)):
        raster.stamp_path(np.asarray(prior, dtype=float).reshape(-1, 2))
    return raster


def greedy(
    umap,
    start,
    radius: float | Footprint,
    budget: float,
    spacing: float = DEFAULT_SPACING,
    reach: float | None = None,
    cell: float | None = None,
    prior=None,
    heading=None,
    max_turn: float | None = None,
    step: float = 1.0,
) -> np.ndarray:
    """Head for the highest uncovered cell in the square window of half-width ``reach`` m
    around the current position (default 1.2 times the footprint's reach, ``1.2 r``: just past the footprint's rim, the best of
    the widths tried; the global best uncovered cell when that window has none), in a
    straight line, until that cell is covered; repeat until ``budget`` m are flown. Coverage is
    kept on a ``CoverageRaster`` (cell <= r/5); a cell is uncovered while less than half of it
    is under the footprint. Returns (M, 2) positions at most ``spacing`` m apart (exactly
    along each straight leg; the polyline's length is the distance flown), inside the bounds
    when the start is. A wider window (a few metres) makes it zigzag between the far sides
    of the patch it already covered and cover less. ``prior`` (N, 2): a path flown before,
    covered from the start. ``heading``, ``max_turn``, ``step``: the turn-limited start (module
    docstring): while its target lies more than ``max_turn`` off the heading, it flies the
    first waypoint of ``lead_in_points`` toward it (at most a U-turn's worth)."""
    fp = _check(radius, spacing, budget)
    lead = _turn(heading, max_turn, step)
    reach = 1.2 * fp.reach if reach is None else float(reach)
    seen = 0.5 * fp.swath  # a point this far abeam is seen (r for a disc)
    raster = _raster(umap, fp, cell, prior)
    pos = _start(start)
    out = [pos.copy()]
    flown = 0.0
    raster.stamp_points(pos)
    density = raster.density
    dn, de = raster.cell_north, raster.cell_east
    rn, re_ = int(math.ceil(reach / dn)), int(math.ceil(reach / de))
    n0, n1 = raster.shape
    lo, hi = [raster.bounds[0], raster.bounds[2]], [raster.bounds[1], raster.bounds[3]]
    turns = int(math.ceil(math.pi / max_turn - 1e-9)) + 1 if lead is not None else 0  # a U-turn at most
    while flown < budget - 1e-12:
        i = int(np.clip((pos[0] - raster.bounds[0]) / dn, 0, n0 - 1))
        j = int(np.clip((pos[1] - raster.bounds[2]) / de, 0, n1 - 1))
        sl = (slice(max(0, i - rn), min(n0, i + rn + 1)), slice(max(0, j - re_), min(n1, j + re_ + 1)))
        window = np.where(raster.coverage[sl] < 0.5, density[sl], -1.0)
        k = int(np.argmax(window))
        if window.flat[k] >= 0:
            ti, tj = np.unravel_index(k, window.shape)
            ti, tj = ti + sl[0].start, tj + sl[1].start
        else:
            whole = np.where(raster.coverage < 0.5, density, -1.0)
            k = int(np.argmax(whole))
            if whole.flat[k] < 0:  # everything is covered: stay put
                break
            ti, tj = np.unravel_index(k, whole.shape)
        target = np.array([raster.north[ti], raster.east[tj]])
        if lead is not None and turns:  # turn toward the target as the vehicle would, re-aimed
            w = lead_in_points(pos, lead, target, max_turn, step)[:1]
            if len(w):
                turns -= 1
                leg = min(step, budget - flown)
                lead = (w[0] - pos) / step
                n = max(1, int(math.ceil(leg / spacing - 1e-9)))
                steps = np.clip(pos + lead * (leg * np.arange(1, n + 1) / n)[:, None], lo, hi)
                raster.stamp_points(steps)
                out.append(steps)
                pos, flown = steps[-1], flown + leg
                continue
        lead = None
        gap = target - pos
        dist = float(np.hypot(*gap))
        # fly until the target's centre is within r (minus a hair, so it counts as covered)
        leg = max(dist - 0.95 * seen, spacing)
        leg = min(leg, budget - flown, dist if dist > 0 else spacing)
        n = max(1, int(math.ceil(leg / spacing - 1e-9)))
        steps = pos + gap / max(dist, 1e-12) * (leg * np.arange(1, n + 1) / n)[:, None]
        raster.stamp_points(steps)
        raster.coverage[ti, tj] = max(raster.coverage[ti, tj], 0.5)  # never chosen twice
        out.append(steps)
        pos = steps[-1]
        flown += leg
    return np.vstack(out)


@dataclass
class ErgodicRun:
    """An SMC run: the positions (M, 2) and the ergodic metric after each step (M,)."""

    positions: np.ndarray
    metric: np.ndarray


def _target_mass(raster: CoverageRaster) -> np.ndarray:
    """The mass ergodic spreads its time over: the residual ``mass (1 - coverage)`` (the map's
    mass where nothing was stamped), or the whole map if nothing is left."""
    residual = raster.mass * (1.0 - raster.coverage)
    return residual if float(residual.sum()) > 1e-12 * raster.total_mass else raster.mass


def _smc_coefficients(raster: CoverageRaster, k: int):
    """Cosine basis on the bounds and the map's coefficients.

    ``f_k(x) = cos(k1 pi (x1 - a1)/L1) cos(k2 pi (x2 - a2)/L2) / h_k`` with ``h_k`` making
    ``||f_k||_2 = 1`` over the domain; ``mu_k = sum_cells p(x) f_k(x)`` with p the residual
    mass (``_target_mass``) normalized to a probability per cell. Returns (w1, w2, norm (k, k),
    mu (k, k))."""
    target = _target_mass(raster)
    return smc_coefficients(raster.bounds, raster.north, raster.east, target / float(target.sum()), k)


def ergodic(
    umap,
    start,
    radius: float | Footprint,
    budget: float,
    spacing: float = DEFAULT_SPACING,
    n_coefficients: int = 30,
    cell: float | None = None,
    prior=None,
    heading=None,
    max_turn: float | None = None,
    step: float = 1.0,
) -> np.ndarray:
    """Spectral Multiscale Coverage (Mathew & Mezić 2011) at constant speed; (M, 2) positions
    every ``spacing`` m up to ``budget`` m. See ``ergodic_run`` for the law."""
    return ergodic_run(umap, start, radius, budget, spacing, n_coefficients, cell, prior, heading, max_turn, step).positions


def ergodic_run(
    umap,
    start,
    radius: float | Footprint,
    budget: float,
    spacing: float = DEFAULT_SPACING,
    n_coefficients: int = 30,
    cell: float | None = None,
    prior=None,
    heading=None,
    max_turn: float | None = None,
    step: float = 1.0,
) -> ErgodicRun:
    """SMC, first-order agent ``x' = u`` with ``|u| = u_max`` (time in units of arc length,
    ``dt = spacing / u_max``):

    ``S_k(t) = int_0^t f_k(x(s)) ds - t mu_k``, ``B = sum_k Lambda_k S_k grad f_k(x)``,
    ``u = -u_max B / |B|``, ``Lambda_k = (1 + |k|^2)^-1.5``, with ``n_coefficients`` basis
    functions per axis on the map bounds. Positions stay in the bounds (clipped). The
    ergodic metric ``phi(t) = sum_k Lambda_k (S_k(t) / t)^2`` is returned per step.
    ``radius`` sets the raster the map's coefficients are taken on (cell <= r/5); with a
    ``prior`` path, of the residual outside its footprint. With ``heading`` and ``max_turn``
    the law's direction is taken only every ``step`` m at first, turned from ``heading`` by at
    most ``max_turn`` per such waypoint (``lead_in_points``), until it lines up (module docstring)."""
    fp = _check(radius, spacing, budget)
    h0 = _turn(heading, max_turn, step)
    lead, turns = h0, int(math.ceil(math.pi / max_turn - 1e-9)) + 1 if h0 is not None else 0
    wp, held = float(step), 0  # the waypoint spacing (``step`` is reused below); samples left on one
    if n_coefficients < 2:
        raise ValueError(f"need at least 2 coefficients per axis, got {n_coefficients}")
    raster = _raster(umap, fp, cell, prior)
    b = raster.bounds
    w1, w2, norm, mu = _smc_coefficients(raster, n_coefficients)
    ks = np.arange(n_coefficients)
    lam = (1.0 + ks[:, None] ** 2 + ks[None, :] ** 2) ** -1.5
    lam_norm = lam * norm  # the basis normalization folds into the weights
    n_steps = int(math.ceil(budget / spacing - 1e-9))
    pos = _start(start)
    lo, hi = np.array([b[0], b[2]]), np.array([b[1], b[3]])
    out = np.empty((n_steps + 1, 2))
    metric = np.empty(n_steps + 1)
    out[0] = pos
    # Z_k = int f_k dt / norm_k (unnormalized basis), so S_k = norm_k Z_k - t mu_k
    z = np.zeros((n_coefficients, n_coefficients))
    t = 0.0
    direction = np.zeros(2)
    step_len = np.full(n_steps + 1, spacing)  # the last step ends exactly on the budget
    if n_steps:
        step_len[n_steps - 1] = budget - spacing * (n_steps - 1)
    for n in range(n_steps + 1):
        dt = step_len[n]  # left Riemann sum: the time spent going to the next position
        a1, a2 = w1 * (pos[0] - b[0]), w2 * (pos[1] - b[2])
        c1, s1, c2, s2 = np.cos(a1), np.sin(a1), np.cos(a2), np.sin(a2)
        z += dt * np.outer(c1, c2)
        t += dt
        s = norm * z - t * mu  # S_k
        metric[n] = float((lam * s * s).sum()) / (t * t)
        if n == n_steps:
            break
        ls = lam_norm * s  # Lambda_k S_k / h_k
        grad = np.array([-(w1 * s1) @ ls @ c2, -c1 @ ls @ (w2 * s2)])
        g = float(np.hypot(*grad))
        outside = np.clip(pos, lo, hi) - pos
        if lead is not None and held > 0:  # on a turned waypoint: keep its direction
            held -= 1
        elif lead is not None and g > 1e-15 and not outside.any():
            w = lead_in_points(pos, lead, pos - 1e3 * wp * grad / g, max_turn, wp)[:1] if turns else []
            if not len(w):  # lined up: the law is free from here
                lead, direction = None, -grad / g
            else:
                turns -= 1
                lead = direction = (w[0] - pos) / wp
                held = max(1, int(round(wp / spacing))) - 1
        elif outside.any():  # a start outside the bounds: fly straight in first
            direction = outside / float(np.hypot(*outside))
        elif g > 1e-15:
            direction = -grad / g
        elif not direction.any():  # only at a fixed point: head for the map's centroid
            p = _target_mass(raster)
            p = p / float(p.sum())
            centroid = np.array([p.sum(axis=1) @ raster.north, p.sum(axis=0) @ raster.east])
            d = centroid - pos
            direction = d / max(float(np.hypot(*d)), 1e-12) if d.any() else np.array([1.0, 0.0])
        step = pos + step_len[n] * direction
        pos = step if outside.any() else np.clip(step, lo, hi)
        out[n + 1] = pos
    return ErgodicRun(out, metric)


def random_walk(
    bounds, start, budget: float, rng: np.random.Generator, spacing: float = DEFAULT_SPACING, turn_std: float = 0.5
) -> np.ndarray:
    """A constant-speed random walk: the heading diffuses by ``turn_std`` rad per sqrt(metre)
    and reflects off the ``bounds``; (M, 2) positions every ``spacing`` m up to ``budget`` m."""
    lo = np.array([bounds[0], bounds[2]], dtype=float)
    hi = np.array([bounds[1], bounds[3]], dtype=float)
    n = int(math.ceil(budget / spacing - 1e-9))
    turns = rng.normal(0.0, turn_std * math.sqrt(spacing), n)
    heading = rng.uniform(0.0, 2.0 * math.pi)
    pos = _start(start).copy()
    out = np.empty((n + 1, 2))
    out[0] = pos
    for k in range(n):
        heading += turns[k]
        v = np.array([math.cos(heading), math.sin(heading)])
        nxt = pos + spacing * v
        for ax in (0, 1):
            if not lo[ax] <= nxt[ax] <= hi[ax]:
                v[ax] = -v[ax]
                nxt[ax] = pos[ax] + spacing * v[ax]
        heading = math.atan2(v[1], v[0])
        pos = np.clip(nxt, lo, hi)
        out[k + 1] = pos
    return out
