"""How looks at a ground point add up (issue 15): within one pass the best look, across passes
independent. Pure numerics.

Search theory (Koopman; Stone, *Theory of Optimal Search*, ch. 2): a look with detection
probability ``p`` leaves the mass ``h (1 - p)``, and independent looks compound,
``P = 1 - prod_i (1 - p_i)``. Consecutive looks of one pass see a point from nearly the same
place and are not independent (counting them so would make the score depend on the tick
rate), so **choice** (``looks: passes``, the default for a ``PoseSensor``): a pass at a cell
is the run of looks without a gap longer than ``gap`` (the footprint's crossing length, two
reaches; time is the arc length flown, so hovering is one pass); a pass scores its best look
and a finished pass folds into ``P = 1 - (1 - P)(1 - p_pass)``. ``looks: best`` keeps the best
look of the whole flight (the earlier rule). A pose-independent ``Footprint`` (the disc) is
always ``best``: its rim weights are area shares, not probabilities, and with ``p = 1``
inside it is the same either way.
"""

from __future__ import annotations

import numpy as np

from companion.sensor.pose import PoseSensor

__all__ = ["LOOKS", "looks_of", "check_looks", "PassLooks", "LayeredLooks", "ArcClock", "crossing_gap"]

LOOKS = ("passes", "best")


def check_looks(looks: str) -> str:
    """``looks`` if it is one of ``LOOKS``, else ``ValueError``."""
    if looks not in LOOKS:
        raise ValueError(f"sensor looks must be passes or best, got {looks!r}")
    return looks


def looks_of(sensor) -> str:
    """``passes`` or ``best`` (module docstring): a ``PoseSensor``'s ``looks``, else ``best``."""
    return str(sensor.looks) if isinstance(sensor, PoseSensor) else "best"


def crossing_gap(footprint) -> float:
    """The gap (m of arc flown) after which a look at a cell starts a new pass: two reaches."""
    return 2.0 * float(footprint.reach)


class PassLooks:
    """Per-cell pass state over ``size`` cells (flat indices): ``done`` (the detection
    probability of the finished passes), ``best`` (the best look of the pass under way) and
    ``last`` (the arc length of the last look). ``probability(cells)`` counts the pass under
    way as finished: ``1 - (1 - done)(1 - best)``. The arrays start as ``np.zeros`` (pages
    committed where looks land)."""

    def __init__(self, size: int, gap: float):
        if not gap > 0:
            raise ValueError(f"the pass gap must be > 0 m, got {gap!r}")
        self.gap = float(gap)
        self.done = np.zeros(int(size), dtype=np.float32)
        self.best = np.zeros(int(size), dtype=np.float32)
        self.last = np.zeros(int(size), dtype=np.float64)

    def reset(self) -> None:
        self.done[:] = 0.0
        self.best[:] = 0.0
        self.last[:] = 0.0

    def probability(self, cells=None) -> np.ndarray:
        """``1 - (1 - done)(1 - best)`` at ``cells`` (default all)."""
        d = self.done if cells is None else self.done[cells]
        b = self.best if cells is None else self.best[cells]
        return 1.0 - (1.0 - d.astype(np.float64)) * (1.0 - b.astype(np.float64))

    def seed(self, probability) -> None:
        """Start from ``probability`` (size,) as finished passes (a map carried over)."""
        self.done[:] = np.clip(np.asarray(probability, dtype=np.float64).reshape(-1), 0.0, 1.0)
        self.best[:] = 0.0
        self.last[:] = 0.0

    def add(self, flat, t, w) -> np.ndarray:
        """Looks ``w`` in [0, 1] at cells ``flat`` at arc lengths ``t`` (any order, broadcast
        together); returns the cells touched (unique). Per cell, in arc order: a look more than
        ``gap`` after the cell's previous one starts a new pass (the one under way folds into
        ``done``), else it joins it (its best look kept)."""
        flat, t, w = (np.asarray(a).reshape(-1) for a in np.broadcast_arrays(flat, t, w))
        keep = w > 0
        flat, t, w = flat[keep].astype(np.intp), t[keep].astype(np.float64), w[keep].astype(np.float64)
        if flat.size == 0:
            return flat
        order = np.lexsort((t, flat))
        flat, t, w = flat[order], t[order], w[order]
        first = np.concatenate([[True], flat[1:] != flat[:-1]])
        prev = np.where(first, self.last[flat], np.concatenate([[0.0], t[:-1]]))
        new = (t - prev) > self.gap
        start = first | new
        starts = np.nonzero(start)[0]
        value = np.maximum.reduceat(w, starts)  # each pass's best look in this batch
        gcell, gfirst, gnew = flat[starts], first[starts], new[starts]
        cell_at = np.nonzero(first)[0]
        cells = flat[cell_at]
        gpos = np.cumsum(gfirst) - 1  # the position of each pass's cell in ``cells``
        glast = np.concatenate([gcell[1:] != gcell[:-1], [True]])
        cont = gfirst & ~gnew  # the batch's first pass at a cell continues the one under way
        value[cont] = np.maximum(value[cont], self.best[gcell[cont]])
        done = self.done[cells].astype(np.float64)
        broke = gnew[gfirst]  # per cell: the pass under way ended before this batch's first look
        done = np.where(broke, 1.0 - (1.0 - done) * (1.0 - self.best[cells]), done)
        keep_mul = np.ones(cells.size)
        np.multiply.at(keep_mul, gpos[~glast], 1.0 - value[~glast])  # passes finished in this batch
        self.done[cells] = 1.0 - (1.0 - done) * keep_mul
        self.best[cells] = value[glast]
        self.last[cells] = t[np.concatenate([cell_at[1:] - 1, [flat.size - 1]])]
        return cells


class ArcClock:
    """The arc length (m) flown along a stream of ground points: the passes' clock."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.s = 0.0
        self._prev: np.ndarray | None = None

    def times(self, points) -> np.ndarray:
        """The arc length at each of ``points`` (M, 2), continuing from the last call."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if pts.shape[0] == 0:
            return np.zeros(0)
        prev = pts[:1] if self._prev is None else self._prev[None, :]
        steps = np.hypot(*np.diff(np.vstack([prev, pts]), axis=0).T)
        out = self.s + np.cumsum(steps)
        self.s = float(out[-1])
        self._prev = pts[-1].copy()
        return out


class LayeredLooks:
    """The planner's pass state (``companion.planner.residual.CoverageField``): two
    ``PassLooks`` layers over one raster, ``PLAN`` (the planned path's footprints) and
    ``FLOWN`` (the poses flown), each with its own clock (the arc length of its segments), so
    that flying the plan does not count as a second look at what the plan already saw: a
    cell's probability is the larger of the two layers'."""

    PLAN, FLOWN = 0, 1

    def __init__(self, size: int, gap: float):
        self.layers = (PassLooks(size, gap), PassLooks(size, gap))
        self.arc = [0.0, 0.0]

    def look(self, layer: int, flat, w, length: float) -> tuple[np.ndarray, np.ndarray]:
        """A segment ``length`` m long of ``layer`` saw ``w`` at cells ``flat``: returns the
        cells touched and their probability (``max`` over the layers)."""
        t = self.arc[layer] + 0.5 * float(length)
        self.arc[layer] += float(length)
        cells = self.layers[layer].add(flat, t, w)
        return cells, np.maximum(self.layers[0].probability(cells), self.layers[1].probability(cells))

    def seed(self, probability) -> None:
        """Both layers start from ``probability`` (size,) as finished passes."""
        for layer in self.layers:
            layer.seed(probability)
