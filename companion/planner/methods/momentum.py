"""The thesis's local methods (§2.2, eq. 2.14-2.16) with Table 2.1 steps: GD, HB, NE, TM.

Written for minimizing ``f = -h`` (SPEC §3). With ``context.adaptive`` a step follows eq. 2.13
per dimension from its Table 2.1 value (the ``adaptive_local`` variant of Test 5, SPEC §4).
"""

from __future__ import annotations

import numpy as np

from companion.planner.local_method import LocalContext, LocalMethodSpec
from companion.planner.optimizers import SignAdaptedStep, descent_gradient
from companion.planner.tuning import Parameters, optimal_parameters

__all__ = ["GradientDescent", "HeavyBall", "Nesterov", "TripleMomentum", "LOCAL_METHODS"]


class GradientDescent:
    """Gradient descent: ``x+ = x - a g(x)`` (Table 2.1: a = 2 / (L + m))."""

    name = "GD"

    def __init__(self, params: Parameters, adaptive: bool = False, up: float = 1.05, down: float = 0.8):
        self.params = params
        self.steps = SignAdaptedStep(params.a, up, down, enabled=adaptive)
        self.x = np.zeros(2)
        self.x_prev = np.zeros(2)

    @classmethod
    def from_context(cls, ctx: LocalContext):
        """Table 2.1's parameters for this method from ``(L, m)``."""
        return cls(optimal_parameters(cls.name, ctx.L, ctx.m), adaptive=ctx.adaptive, up=ctx.up, down=ctx.down)

    def reset(self, x: np.ndarray) -> None:
        self.x = np.array(x, dtype=float)
        self.x_prev = self.x.copy()
        self.steps.reset()

    def _advance(self, new: np.ndarray) -> np.ndarray:
        self.x_prev, self.x = self.x, new
        return self.x

    def step(self, surface) -> np.ndarray:
        g = descent_gradient(surface, self.x)
        return self._advance(self.x - self.steps.update(g) * g)


class HeavyBall(GradientDescent):
    """Eq. 2.14, Polyak's heavy ball: ``x+ = x - a g(x) + b (x - x_prev)``."""

    name = "HB"

    def step(self, surface) -> np.ndarray:
        g = descent_gradient(surface, self.x)
        return self._advance(self.x - self.steps.update(g) * g + self.params.b * (self.x - self.x_prev))


class Nesterov(GradientDescent):
    """Eq. 2.15 (SPEC §3 erratum, standard form): ``y = x + b (x - x_prev)``, ``x+ = y - a g(y)``."""

    name = "NE"

    def step(self, surface) -> np.ndarray:
        y = self.x + self.params.b * (self.x - self.x_prev)
        g = descent_gradient(surface, y)
        return self._advance(y - self.steps.update(g) * g)


class TripleMomentum(GradientDescent):
    """Eq. 2.16, Van Scoy et al. (2018) standard form (SPEC §3).

    ``xi+ = (1 + b) xi - b xi_prev - a g(y)``, ``y = (1 + c) xi - c xi_prev``; the output
    iterate is ``x = (1 + d) xi - d xi_prev``.
    """

    name = "TM"

    def reset(self, x: np.ndarray) -> None:
        super().reset(x)
        self.xi = self.x.copy()
        self.xi_prev = self.x.copy()

    def step(self, surface) -> np.ndarray:
        p = self.params
        y = (1.0 + p.c) * self.xi - p.c * self.xi_prev
        g = descent_gradient(surface, y)
        xi_new = (1.0 + p.b) * self.xi - p.b * self.xi_prev - self.steps.update(g) * g
        self.xi_prev, self.xi = self.xi, xi_new
        return self._advance((1.0 + p.d) * self.xi - p.d * self.xi_prev)


LOCAL_METHODS = tuple(
    LocalMethodSpec(cls.name, (cls.__doc__ or "").splitlines()[0], cls.from_context)
    for cls in (GradientDescent, HeavyBall, Nesterov, TripleMomentum)
)
