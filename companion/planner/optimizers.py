"""First-order methods of §2.2 as small step objects (SPEC §3), written for minimizing f = -h.

Each object keeps its own memory (previous iterate, adaptive steps). ``reset(x)`` starts it
fresh at ``x`` (its previous iterate := ``x``, adaptive steps back to their initial values);
``step(grad)`` takes one iteration, where ``grad(p)`` returns the gradient of ``f`` at ``p``
(``-`` the map's gradient), and returns the new output iterate.

With ``adaptive=True`` a local method's step follows eq. 2.13 per dimension, starting from
its Table 2.1 value (the ``adaptive_local`` variant of the thesis's Test 5, SPEC §4).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from companion.planner.tuning import Parameters

__all__ = [
    "GradientFn",
    "AdaptiveStep",
    "GradientDescent",
    "HeavyBall",
    "Nesterov",
    "TripleMomentum",
    "make_local",
]

GradientFn = Callable[[np.ndarray], np.ndarray]


class _SignAdaptedStep:
    """Eq. 2.13 per dimension: a_i <- up * a_i when g_i keeps its sign, else down * a_i."""

    def __init__(self, a0, up: float, down: float, enabled: bool = True):
        self.a0 = np.broadcast_to(np.asarray(a0, dtype=float), (2,)).copy()
        self.up, self.down, self.enabled = up, down, enabled
        self.reset()

    def reset(self) -> None:
        self.a = self.a0.copy()
        self.prev_grad: np.ndarray | None = None

    def update(self, g: np.ndarray) -> np.ndarray:
        if self.enabled and self.prev_grad is not None:
            self.a = np.where(g * self.prev_grad > 0, self.a * self.up, self.a * self.down)
        self.prev_grad = g
        return self.a


class AdaptiveStep:
    """Eq. 2.13 (Almeida & Silva): per-dimension sign-adapted steps on the normalized gradient.

    ``x_i+ = x_i - a_i g_i / ||g||``; defaults a0 = 0.5, u = 1.05, d = 0.8 (SPEC §3).
    """

    name = "Adaptive"

    def __init__(self, a0: float = 0.5, up: float = 1.05, down: float = 0.8):
        self.steps = _SignAdaptedStep(a0, up, down)
        self.x = np.zeros(2)

    def reset(self, x: np.ndarray) -> None:
        self.x = np.array(x, dtype=float)
        self.steps.reset()

    def step(self, grad: GradientFn) -> np.ndarray:
        g = grad(self.x)
        norm = float(np.hypot(g[0], g[1]))
        if norm == 0.0:
            return self.x  # an exact plateau: no direction to move in
        a = self.steps.update(g)
        self.x = self.x - a * g / norm
        return self.x


class GradientDescent:
    """Gradient descent: ``x+ = x - a g(x)`` (Table 2.1: a = 2 / (L + m))."""

    name = "GD"

    def __init__(self, params: Parameters, adaptive: bool = False, up: float = 1.05, down: float = 0.8):
        self.params = params
        self.steps = _SignAdaptedStep(params.a, up, down, enabled=adaptive)
        self.x = np.zeros(2)
        self.x_prev = np.zeros(2)

    def reset(self, x: np.ndarray) -> None:
        self.x = np.array(x, dtype=float)
        self.x_prev = self.x.copy()
        self.steps.reset()

    def _advance(self, new: np.ndarray) -> np.ndarray:
        self.x_prev, self.x = self.x, new
        return self.x

    def step(self, grad: GradientFn) -> np.ndarray:
        g = grad(self.x)
        return self._advance(self.x - self.steps.update(g) * g)


class HeavyBall(GradientDescent):
    """Eq. 2.14, Polyak's heavy ball: ``x+ = x - a g(x) + b (x - x_prev)``."""

    name = "HB"

    def step(self, grad: GradientFn) -> np.ndarray:
        g = grad(self.x)
        return self._advance(self.x - self.steps.update(g) * g + self.params.b * (self.x - self.x_prev))


class Nesterov(GradientDescent):
    """Eq. 2.15 (SPEC §3 erratum, standard form): ``y = x + b (x - x_prev)``, ``x+ = y - a g(y)``."""

    name = "NE"

    def step(self, grad: GradientFn) -> np.ndarray:
        y = self.x + self.params.b * (self.x - self.x_prev)
        g = grad(y)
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

    def step(self, grad: GradientFn) -> np.ndarray:
        p = self.params
        y = (1.0 + p.c) * self.xi - p.c * self.xi_prev
        g = grad(y)
        xi_new = (1.0 + p.b) * self.xi - p.b * self.xi_prev - self.steps.update(g) * g
        self.xi_prev, self.xi = self.xi, xi_new
        return self._advance((1.0 + p.d) * self.xi - p.d * self.xi_prev)


_LOCAL = {"GD": GradientDescent, "HB": HeavyBall, "NE": Nesterov, "TM": TripleMomentum}


def make_local(name: str, params: Parameters, adaptive: bool = False, up: float = 1.05, down: float = 0.8):
    """The local method ``name`` (GD, HB, NE, TM) with Table 2.1 ``params``."""
    try:
        cls = _LOCAL[name.upper()]
    except KeyError:
        raise ValueError(f"unknown local method {name!r} (choose from {', '.join(_LOCAL)})") from None
    return cls(params, adaptive=adaptive, up=up, down=down)
