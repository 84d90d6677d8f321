"""Checking that an end point is a true local maximum of a mixture (for tests and benchmarks).

A point ``x`` is *verified* when a trust-region Newton polish of the continuous mixture from
``x`` (scipy's ``trust-exact`` on ``-h / h(x)``, analytic gradient and Hessian) ends at a
critical point ``x*`` whose Hessian is negative definite and that lies within ``radius`` of
``x``. On a grid made from a mixture, pass the mixture (``grid.source``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from companion.maps import GaussianMixture

__all__ = ["MaximumCheck", "check_local_maximum"]


@dataclass(frozen=True)
class MaximumCheck:
    verified: bool
    maximum: np.ndarray  # x*, the polished critical point
    distance: float  # ||x - x*||
    hessian_eigenvalues: np.ndarray  # of the Hessian of h at x*
    gradient_norm: float  # ||grad h(x*)||


def check_local_maximum(gm: GaussianMixture, x, radius: float = 0.05) -> MaximumCheck:
    """Is ``x`` within ``radius`` of a strict local maximum of ``gm``?"""
    x = np.asarray(x, dtype=float)
    scale = float(gm.value(x))
    if not (np.all(np.isfinite(x)) and scale > 1e-300):
        # Off in the flat far field (h underflows): no peak can be within reach.
        return MaximumCheck(False, x, np.inf, np.full(2, np.nan), np.nan)
    try:
        with np.errstate(all="ignore"):
            res = minimize(
                lambda p: -float(gm.value(p)) / scale,
                x,
                jac=lambda p: -gm.gradient(p) / scale,
                hess=lambda p: -gm.hessian(p) / scale,
                method="trust-exact",
                options={"gtol": 1e-10, "maxiter": 200},
            )
    except (ValueError, np.linalg.LinAlgError, FloatingPointError):
        return MaximumCheck(False, x, np.inf, np.full(2, np.nan), np.nan)
    xs = res.x
    eig = np.linalg.eigvalsh(gm.hessian(xs))
    gnorm = float(np.linalg.norm(gm.gradient(xs)))
    dist = float(np.linalg.norm(xs - x))
    # Negative definite relative to the peak's own scale, gradient ~ 0 relative to it too.
    peak = max(float(gm.value(xs)), 1e-300)
    ok = bool(eig.max() < -1e-9 * peak and gnorm <= 1e-6 * peak and dist <= radius)
    return MaximumCheck(ok, xs, dist, eig, gnorm)
