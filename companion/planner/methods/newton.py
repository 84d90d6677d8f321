"""Our local method: trust-region Newton on the map's curvature ("A+TRN", SPEC-style note).

Not in the thesis. In SPEC §3 terms, for maximizing h (minimizing f = -h), with gradient
``g = grad h(x)`` and Hessian ``H`` (analytic on a mixture, the bilinear finite-difference
Hessian on a grid), eigen-decomposed ``H = sum_i l_i v_i v_i^T``:

* along each direction with ``l_i < 0`` (the map curves down) take the Newton component
  ``-(g . v_i) / l_i``; along a direction with ``l_i >= 0`` take ``r (g . v_i) / ||g||``
  (a normalized-gradient step, as the adaptive method does on a plateau);
* clip the step to the trust radius ``r``: ``p = min(1, r / ||p||) p``;
* judge it by ``rho = (h(x + p) - h(x)) / (g.p + p^T H p / 2)``: if ``h`` did not increase,
  halve ``p`` and try again (still the same iteration); ``r <- r / 2`` if ``rho < 1/4``,
  ``r <- 2 r`` if ``rho > 3/4`` and the step was clipped.

Near a non-degenerate maximum ``H`` is negative definite, every step is a plain Newton step
and convergence is quadratic: a handful of iterations from the supervisor's switch point
to the stopping tolerance, where the Table 2.1 methods need tens (their steps are tuned for
the sharpest Gaussian of the map, ``L``, and crawl on flat peaks). Every accepted step
increases ``h``, so it cannot be thrown off a peak by momentum.
"""

from __future__ import annotations

import numpy as np

from companion.planner.local_method import LocalContext, LocalMethodSpec

__all__ = ["TrustRegionNewton", "LOCAL_METHODS"]


class TrustRegionNewton:
    """Trust-region Newton ascent on ``umap`` with the step-object interface of optimizers."""

    name = "TRN"

    def __init__(self, umap, radius0: float = 0.5, max_radius: float = 8.0, max_halvings: int = 30):
        if not hasattr(umap, "value_gradient_hessian"):
            raise TypeError(f"{type(umap).__name__} has no Hessian: trust-region Newton needs one")
        self.map = umap
        self.radius0 = float(radius0)
        self.max_radius = float(max_radius)
        self.max_halvings = max_halvings
        self.x = np.zeros(2)
        self.radius = self.radius0

    def reset(self, x: np.ndarray) -> None:
        self.x = np.array(x, dtype=float)
        self.radius = self.radius0

    def _proposal(self, g: np.ndarray, H: np.ndarray) -> np.ndarray:
        lam, vec = np.linalg.eigh(H)
        gv = vec.T @ g
        gnorm = float(np.hypot(g[0], g[1]))
        comp = np.where(lam < 0, -gv / np.where(lam < 0, lam, -1.0), self.radius * gv / max(gnorm, 1e-300))
        p = vec @ comp
        n = float(np.hypot(p[0], p[1]))
        return p * (self.radius / n) if n > self.radius else p

    @classmethod
    def from_context(cls, ctx: LocalContext) -> "TrustRegionNewton":
        """Its trust radius starts at the adaptive step's ``a0``."""
        return cls(ctx.surface, radius0=ctx.a0)

    def step(self, surface=None) -> np.ndarray:  # the surface it was built on (the map's Hessian)
        x = self.x
        h0, g, H = self.map.value_gradient_hessian(x)
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(H))):
            raise FloatingPointError("trust-region Newton: non-finite gradient or Hessian")
        if g[0] == 0.0 and g[1] == 0.0:
            return x  # a critical point: nothing to improve
        p = self._proposal(g, H)
        clipped = abs(float(np.hypot(p[0], p[1])) - self.radius) < 1e-12
        for _ in range(self.max_halvings):
            predicted = float(g @ p + 0.5 * p @ H @ p)
            gain = float(self.map.value(x + p)) - h0
            if gain > 0 or predicted <= 0:
                break
            p = 0.5 * p
            clipped = False
        rho = gain / predicted if predicted > 0 else 0.0
        if rho < 0.25:
            self.radius = max(0.5 * self.radius, 1e-6)
        elif rho > 0.75 and clipped:
            self.radius = min(2.0 * self.radius, self.max_radius)
        self.x = x + p
        return self.x


LOCAL_METHODS = (
    LocalMethodSpec("TRN", "our own: trust-region Newton on the map's curvature", TrustRegionNewton.from_context),
)
