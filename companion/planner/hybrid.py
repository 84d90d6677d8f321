"""§2.4 the hybrid algorithm: a supervisor switching between a global and a local method.

Global method: the adaptive step (eq. 2.13). Local method: any registered in
``companion.planner.methods`` (GD, HB, NE, TM with Table 2.1 parameters from the GM oracle,
Algorithm 2.3; TRN, ours). The supervisor (eq. 2.35–2.36, Fig. 2.10)
computes the second differences of ``h`` along each axis at every iterate, with step ``dx``
(the cell size on a grid, 0.1 m by default on a continuous map), and makes the local method
active iff ``min_i d2h_i(x) <= -m`` (SPEC §4). On every switch the entering method starts
fresh at the current iterate. Stopping (eq. 2.29): ``||x_k - x_{k-1}|| <= tol``.

``HybridOptimizer`` exposes one iteration at a time (the waypoint generator flies the
iterates); ``maximize`` runs it to convergence.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from companion.maps import GridMap
from companion.planner.local_method import LocalContext
from companion.planner.methods import hybrid_methods, local_spec
from companion.planner.optimizers import AdaptiveStep
from companion.planner.oracle import map_oracle

__all__ = ["METHODS", "HybridOptimizer", "Result", "maximize"]

# Method name -> short name of its local method (None: the adaptive step alone); from the registry.
METHODS = {name: (None if local_spec(name) is None else local_spec(name).name) for name in hybrid_methods()}

GLOBAL, LOCAL = "global", "local"


@dataclass
class Result:
    """Outcome of ``maximize``: final iterate, iteration count, convergence, path, switches."""

    x: np.ndarray
    iterations: int
    converged: bool
    path: np.ndarray  # (iterations + 1, 2): x0 then every iterate
    switches: list[tuple[int, str]] = field(default_factory=list)  # (iteration, entered mode)
    method: str = "A+HB"


class HybridOptimizer:
    """The hybrid algorithm of §2.4, one iteration per ``step()``, for maximizing ``umap``.

    ``method`` is one of ``METHODS``. ``adaptive_local`` makes the local step follow eq. 2.13
    (Test 5). ``oracle`` overrides ``(L, m)``; by default it comes from ``map_oracle``.
    """

    def __init__(
        self,
        umap,
        method: str = "A+HB",
        *,
        adaptive_local: bool = False,
        a0: float = 0.5,
        up: float = 1.05,
        down: float = 0.8,
        dx: float = 0.1,
        oracle: tuple[float, float] | None = None,
    ):
        spec = local_spec(method)  # ValueError naming the choices for an unknown method
        self.map = umap
        self.method = method
        self.dx = umap.resolution if isinstance(umap, GridMap) else float(dx)
        self.L, self.m = oracle if oracle is not None else map_oracle(umap)
        self.global_method = AdaptiveStep(a0, up, down)
        if spec is None:
            self.local_method = None
        else:
            ctx = LocalContext(umap, self.L, self.m, adaptive=adaptive_local, a0=a0, up=up, down=down)
            self.local_method = spec.build(ctx)
        self.x = np.zeros(2)
        self.mode = GLOBAL
        self.iteration = 0

    def supervisor_wants_local(self, x: np.ndarray) -> bool:
        """Eq. 2.35–2.36: local iff the most negative second difference is at most ``-m``."""
        if self.local_method is None:
            return False
        sd = self.map.second_differences(x, self.dx)
        return bool(min(sd[0], sd[1]) <= -self.m)

    def reset(self, x0) -> None:
        """Start at ``x0`` in the mode the supervisor picks there."""
        self.x = np.array(x0, dtype=float).reshape(2)
        if not np.all(np.isfinite(self.x)):
            raise ValueError(f"start point must be finite, got {x0!r}")
        self.iteration = 0
        self.mode = LOCAL if self.supervisor_wants_local(self.x) else GLOBAL
        self._active().reset(self.x)

    def _active(self):
        return self.local_method if self.mode == LOCAL else self.global_method

    def step(self) -> tuple[np.ndarray, str | None]:
        """One iteration; returns the new iterate and the mode entered at it (or None).

        The supervisor looks at the current iterate first: if it asks for the other mode,
        that method starts fresh here and takes the step.
        """
        switched = None
        wants = LOCAL if self.supervisor_wants_local(self.x) else GLOBAL
        if wants != self.mode:
            self.mode = wants
            self._active().reset(self.x)
            switched = wants
        new = np.array(self._active().step(self.map), dtype=float)
        if not np.all(np.isfinite(new)):
            raise FloatingPointError(f"{self.method} diverged at iteration {self.iteration + 1}")
        self.x = new
        self.iteration += 1
        return self.x, switched


def maximize(
    umap,
    x0,
    method: str = "A+HB",
    tol: float = 1e-4,
    max_iter: int = 2000,
    *,
    adaptive_local: bool = False,
    a0: float = 0.5,
    up: float = 1.05,
    down: float = 0.8,
    dx: float = 0.1,
    oracle: tuple[float, float] | None = None,
) -> Result:
    """Climb ``umap`` from ``x0`` with the hybrid ``method`` until a step is at most ``tol``.

    Returns a ``Result``; ``converged`` is False when ``max_iter`` iterations did not meet the
    stopping criterion (eq. 2.29).
    """
    opt = HybridOptimizer(
        umap, method, adaptive_local=adaptive_local, a0=a0, up=up, down=down, dx=dx, oracle=oracle
    )
    opt.reset(x0)
    path = [opt.x.copy()]
    switches: list[tuple[int, str]] = []
    converged = False
    for _ in range(max_iter):
        prev = opt.x
        x, switched = opt.step()
        if switched:
            switches.append((opt.iteration - 1, switched))
        path.append(x.copy())
        if np.hypot(*(x - prev)) <= tol:
            converged = True
            break
    return Result(opt.x.copy(), opt.iteration, converged, np.array(path), switches, method)
