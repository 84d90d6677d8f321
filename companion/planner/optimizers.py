"""The global method of §2.2 (the adaptive step, eq. 2.13) and its per-dimension step rule.

Step objects (SPEC §3) keep their own memory; ``reset(x)`` starts one fresh at ``x``;
``step(surface)`` takes one iteration maximizing ``surface`` (minimizing ``f = -h``). The
local methods (GD, HB, NE, TM, TRN, ...) live in ``companion.planner.methods``, one module per
family, and reuse ``SignAdaptedStep`` for the ``adaptive_local`` variant (Test 5, SPEC §4).
"""

from __future__ import annotations

import numpy as np

__all__ = ["SignAdaptedStep", "AdaptiveStep", "descent_gradient"]


def descent_gradient(surface, x: np.ndarray) -> np.ndarray:
    """The gradient of ``f = -h`` at ``x``: minus the surface's gradient (we maximize ``h``)."""
    return -surface.gradient(x)


class SignAdaptedStep:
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
        self.steps = SignAdaptedStep(a0, up, down)
        self.x = np.zeros(2)

    def reset(self, x: np.ndarray) -> None:
        self.x = np.array(x, dtype=float)
        self.steps.reset()

    def step(self, surface) -> np.ndarray:
        g = descent_gradient(surface, self.x)
        norm = float(np.hypot(g[0], g[1]))
        if norm == 0.0:
            return self.x  # an exact plateau: no direction to move in
        a = self.steps.update(g)
        self.x = self.x - a * g / norm
        return self.x
