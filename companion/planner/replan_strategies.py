"""Issue 12: two more options for a replan's choice, a greedy sequence and an ergodic spread.

``replan_choice.choose`` compares paths from the replan point by residual mass per metre. Its
climb, spiral and jumps all head for one place; these two build a path step by step over a
sampling of the new map's residual (``h_res``, coverage carried, the committed path included):

* ``greedy_sequence``: a few ``step`` m waypoints, each toward the richest uncovered sample
  within ``reach`` of the current waypoint (the whole sampling if none is left there), the
  heading turned by at most ``max_turn`` per waypoint; the samples within ``radius`` of each
  segment flown are then covered (its own footprint is never headed for twice).
* ``ergodic_sequence``: Spectral Multiscale Coverage (Mathew & Mezić 2011, the law of
  ``evaluation.baselines.ergodic_run``) over the residual sampled on a grid of the bounds,
  ``x' = -B / |B|``, ``B = sum_k Lambda_k S_k grad f_k(x)``, ``Lambda_k = (1 + |k|^2)^-1.5``,
  steered once per ``step`` m waypoint (the heading turned toward ``-B`` by at most
  ``max_turn``), the time integrals ``S_k`` taken over each leg at ``SUBSTEPS`` midpoints: the
  path spreads its time over the residual's peaks in proportion to their mass instead of
  climbing the nearest.

Both are computed from the new map and the committed prefix only (no window length: the
next update's time is unknown); the choice scores them as it scores the others, and after one
of them the machine climbs afresh at its end. Pure numerics.
"""

from __future__ import annotations

import math

import numpy as np

from companion.planner.smc_basis import smc_coefficients

__all__ = ["SUBSTEPS", "local_grid", "greedy_sequence", "ergodic_sequence"]

SUBSTEPS = 4  # midpoints per leg of the SMC time integrals


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float).reshape(2)
    n = math.hypot(v[0], v[1])
    if not n > 0:
        raise ValueError(f"a heading must be a non-zero (north, east) vector, got {v!r}")
    return v / n


def _turn_toward(h: np.ndarray, d: np.ndarray, limit: float) -> np.ndarray:
    """Unit heading ``h`` turned toward direction ``d`` by at most ``limit`` rad."""
    ang = math.atan2(h[0] * d[1] - h[1] * d[0], h[0] * d[0] + h[1] * d[1])
    a = max(-limit, min(limit, ang))
    c, s = math.cos(a), math.sin(a)
    return np.array([c * h[0] - s * h[1], s * h[0] + c * h[1]])


def _clip(p: np.ndarray, bounds) -> np.ndarray:
    return np.array([min(max(p[0], bounds[0]), bounds[1]), min(max(p[1], bounds[2]), bounds[3])])


def local_grid(x, bounds, half_width: float, spacing: float) -> np.ndarray:
    """The (n, 2) nodes ``spacing`` m apart of the square of ``half_width`` m around ``x``,
    inside ``bounds`` (north_min, north_max, east_min, east_max)."""
    x = np.asarray(x, dtype=float).reshape(2)
    if not (spacing > 0 and half_width >= 0):
        raise ValueError(f"need spacing > 0 and half_width >= 0, got {spacing}, {half_width}")
    k = int(math.floor(half_width / spacing + 1e-9))
    off = spacing * np.arange(-k, k + 1)
    n, e = x[0] + off, x[1] + off
    n = n[(n >= bounds[0]) & (n <= bounds[1])]
    e = e[(e >= bounds[2]) & (e <= bounds[3])]
    nn, ee = np.meshgrid(n, e, indexing="ij")
    return np.stack([nn.ravel(), ee.ravel()], axis=1)


def greedy_sequence(x, heading, pts, vals, bounds, *, radius: float, reach: float, max_turn: float,
                    step: float, depth: int) -> np.ndarray | None:
    """``depth`` waypoints (k, 2) after ``x`` (module docstring) over samples ``pts`` (n, 2) of
    the residual ``vals`` (n,); None if no sample has residual left."""
    p = np.asarray(x, dtype=float).reshape(2)
    h = _unit(heading)
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    v = np.where(np.asarray(vals, dtype=float).reshape(-1) > 0, np.asarray(vals, dtype=float).reshape(-1), 0.0)
    pn, pe = pts[:, 0].copy(), pts[:, 1].copy()
    reach2, r2 = reach * reach, radius * radius
    out = []
    for _ in range(depth):
        dn, de = pn - p[0], pe - p[1]
        near = np.where(dn * dn + de * de <= reach2, v, 0.0)
        k = int(np.argmax(near))
        if not near[k] > 0:
            k = int(np.argmax(v))
            if not v[k] > 0:
                break
        to = pts[k] - p
        if math.hypot(to[0], to[1]) > 1e-9:
            h = _turn_toward(h, to, max_turn)
        q = _clip(p + step * h, bounds)
        d = q - p
        dd = float(d @ d)
        if dd < 1e-18:  # pinned at the bounds
            break
        t = np.clip((dn * d[0] + de * d[1]) / dd, 0.0, 1.0)  # the footprint of the leg p-q
        en, ee = dn - t * d[0], de - t * d[1]
        v[en * en + ee * ee <= r2] = 0.0
        h = d / math.sqrt(dd)
        out.append(q)
        p = q
    return np.array(out) if out else None


def ergodic_sequence(x, heading, north, east, vals, bounds, *, max_turn: float, step: float, length: float,
                     n_coefficients: int = 8) -> np.ndarray | None:
    """SMC waypoints (k, 2), ``step`` m apart over ``length`` m, from ``x`` leaving along
    ``heading`` (module docstring), over the residual ``vals`` (len(north), len(east)) sampled
    at the grid ``north`` x ``east``; None if no residual is left."""
    b = [float(v) for v in bounds]
    p = np.asarray(x, dtype=float).reshape(2)
    h = _unit(heading)
    mass = np.maximum(np.asarray(vals, dtype=float), 0.0)
    total = float(mass.sum())
    if not total > 0:
        return None
    ks = np.arange(n_coefficients)
    w1, w2, norm, mu = smc_coefficients(b, north, east, mass / total, n_coefficients)
    lam = (1.0 + ks[:, None] ** 2 + ks[None, :] ** 2) ** -1.5
    a, bm = lam * norm * norm, lam * norm * mu  # Lambda_k S_k / h_k = a Z - t bm (Z: the unnormalized integrals)
    frac = (np.arange(SUBSTEPS) + 0.5) / SUBSTEPS
    z = np.zeros_like(mu)
    t, out = 0.0, []
    for _ in range(int(math.floor(length / step + 1e-9))):
        a1, a2 = w1 * (p[0] - b[0]), w2 * (p[1] - b[2])
        ca1, ca2 = np.cos(a1), np.cos(a2)
        ls = a * z - t * bm
        grad = np.array([-(w1 * np.sin(a1)) @ ls @ ca2, -ca1 @ ls @ (w2 * np.sin(a2))])
        if t == 0.0 or math.hypot(grad[0], grad[1]) <= 1e-15:  # at the start S = 0: one sub-step's worth
            ls = a * (step / SUBSTEPS) * np.outer(ca1, ca2) - (step / SUBSTEPS) * bm
            grad = np.array([-(w1 * np.sin(a1)) @ ls @ ca2, -ca1 @ ls @ (w2 * np.sin(a2))])
        if math.hypot(grad[0], grad[1]) > 1e-15:
            h = _turn_toward(h, -grad, max_turn)
        q = _clip(p + step * h, b)
        seg = p + frac[:, None] * (q - p)[None, :]  # the leg's time integral, midpoint rule
        z += (step / SUBSTEPS) * (np.cos(np.outer(seg[:, 0] - b[0], w1)).T @ np.cos(np.outer(seg[:, 1] - b[2], w2)))
        t += step
        p = q
        out.append(p.copy())
    return np.array(out) if out else None
