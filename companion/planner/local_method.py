"""The contract of a local method of the hybrid algorithm (§2.4; issue 10's seam).

A local method is a small step object maximizing a *surface* (any map with ``value``,
``gradient``, ...; the map itself or the coverage mode's residual map):

* ``reset(x)`` starts it fresh at ``x`` (2,) (its memory: previous iterate, adaptive steps);
* ``step(surface)`` takes one iteration on ``surface`` and returns the new iterate (2,).

It is built by its ``LocalMethodSpec.build(context)`` from a ``LocalContext`` (the surface,
the curvature bounds ``(L, m)`` of Algorithm 2.3 and the adaptive-step settings). A module in
``companion.planner.methods`` declares its specs in ``LOCAL_METHODS``; the registry there finds
it, and the hybrid names (``"A+" + name``), the config's choices and the benchmarks follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np

__all__ = ["LocalMethod", "LocalContext", "LocalMethodSpec"]


@runtime_checkable
class LocalMethod(Protocol):
    """One iteration at a time on a surface to maximize (SPEC §3)."""

    name: str

    def reset(self, x: np.ndarray) -> None: ...

    def step(self, surface: Any) -> np.ndarray: ...


@dataclass(frozen=True)
class LocalContext:
    """What a local method may be built from: the surface, Algorithm 2.3's ``(L, m)``, and the
    adaptive step's settings (eq. 2.13: ``adaptive`` per-dimension steps from ``a0``, ``up``,
    ``down``; SPEC §4's ``adaptive_local``)."""

    surface: Any
    L: float
    m: float
    adaptive: bool = False
    a0: float = 0.5
    up: float = 1.05
    down: float = 0.8


@dataclass(frozen=True)
class LocalMethodSpec:
    """A registered local method: its short ``name`` (hybrid name ``"A+" + name``), a one-line
    ``summary`` and ``build(context) -> LocalMethod``."""

    name: str
    summary: str
    build: Callable[[LocalContext], LocalMethod]

    @property
    def hybrid_name(self) -> str:
        return "A+" + self.name
