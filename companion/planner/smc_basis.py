"""The cosine basis of Spectral Multiscale Coverage (Mathew & Mezić 2011) on a rectangle, and a
mass's coefficients in it: shared by the ergodic baseline (``evaluation.baselines``) and the
planner's ergodic replan sequence (``planner.replan_strategies``)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["smc_coefficients"]


def smc_coefficients(bounds, north, east, p, k: int):
    """``f_k(x) = cos(k1 pi (x1 - a1)/L1) cos(k2 pi (x2 - a2)/L2) / h_k`` on ``bounds`` (a1, b1,
    a2, b2), ``h_k`` making ``||f_k||_2 = 1``; ``mu_k = sum_cells p(x) f_k(x)`` for ``p``, a
    probability per cell of the grid ``north`` x ``east`` (len(north), len(east)). Returns
    (w1, w2, norm (k, k), mu (k, k))."""
    b = [float(v) for v in bounds]
    L1, L2 = b[1] - b[0], b[3] - b[2]
    ks = np.arange(k)
    w1, w2 = ks * math.pi / L1, ks * math.pi / L2
    h1 = np.where(ks == 0, 1.0, math.sqrt(0.5)) * math.sqrt(L1)
    h2 = np.where(ks == 0, 1.0, math.sqrt(0.5)) * math.sqrt(L2)
    norm = 1.0 / np.outer(h1, h2)
    c1 = np.cos(np.outer(w1, np.asarray(north, dtype=float) - b[0]))  # (k, n0)
    c2 = np.cos(np.outer(w2, np.asarray(east, dtype=float) - b[2]))  # (k, n1)
    mu = (c1 @ p @ c2.T) * norm
    return w1, w2, norm, mu
