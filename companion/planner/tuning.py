"""Table 2.1: optimal parameters of the first-order methods from the curvature bounds (L, m)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Parameters", "optimal_parameters", "LOCAL_METHODS"]

LOCAL_METHODS = ("GD", "HB", "NE", "TM")


@dataclass(frozen=True)
class Parameters:
    """Step ``a`` and momentum ``b``; Triple Momentum also uses ``c`` (gamma) and ``d`` (delta)."""

    a: float
    b: float = 0.0
    c: float = 0.0
    d: float = 0.0


def optimal_parameters(method: str, L: float, m: float) -> Parameters:
    """Table 2.1 for ``method`` in GD, HB, NE, TM, with condition number ``k = L / m``."""
    if not (math.isfinite(L) and math.isfinite(m) and L > 0 and m > 0):
        raise ValueError(f"curvature bounds must be positive and finite, got L={L}, m={m}")
    if m > L:
        raise ValueError(f"m must not exceed L, got L={L}, m={m}")
    k = L / m
    name = method.upper()
    if name == "GD":
        return Parameters(a=2.0 / (L + m))
    if name == "NE":
        s = math.sqrt(3.0 * k + 1.0)
        return Parameters(a=4.0 / (3.0 * L + m), b=(s - 2.0) / (s + 2.0))
    if name == "HB":
        return Parameters(
            a=4.0 / (math.sqrt(L) + math.sqrt(m)) ** 2,
            b=((math.sqrt(k) - 1.0) / (math.sqrt(k) + 1.0)) ** 2,
        )
    if name == "TM":
        rho = 1.0 - 1.0 / math.sqrt(k)
        return Parameters(
            a=(1.0 + rho) / L,
            b=rho**2 / (2.0 - rho),
            c=rho**2 / ((1.0 + rho) * (2.0 - rho)),
            d=rho**2 / (1.0 - rho**2) if rho < 1.0 else math.inf,
        )
    raise ValueError(f"unknown local method {method!r} (choose from {', '.join(LOCAL_METHODS)})")
