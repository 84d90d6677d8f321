"""The surface a fleet member climbs: the fleet's residual map with the others' claims masked.

``ClaimedSurface(residual, centres, sigma, depth)`` is ``S(x) = R(x) w(x)`` with the mask

    w(x) = prod_k (1 - a exp(-|x - c_k|^2 / (2 s^2)))

over the peaks ``c_k`` another member wins now (our choice, issue 18: a smooth, bounded dent of
depth ``a`` and width ``s`` around each claimed peak, so the optimizers, the spiral fit and the
candidates see another member's peak as nearly surveyed and the climb turns away from it
instead of crossing it). Value, gradient, Hessian and second differences follow by the product
rule (``grad w = w sum g_k``, ``hess w = w ((sum g)(sum g)^T - sum g_k g_k^T + sum H_k / f_k)``
with ``f_k = 1 - b_k``, ``g_k = grad f_k / f_k``); with no claims it returns ``R``'s numbers.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ClaimedSurface"]


class ClaimedSurface:
    """``R w`` (module docstring); ``residual`` implements the map interface."""

    def __init__(self, residual, centres, sigma: float, depth: float = 0.98) -> None:
        self.residual = residual
        self.bounds = residual.bounds
        if hasattr(residual, "resolution"):
            self.resolution = residual.resolution
        self.centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        self.s2 = float(sigma) ** 2
        self.a = float(depth)

    def set_claims(self, centres) -> None:
        self.centres = np.asarray(centres, dtype=float).reshape(-1, 2)

    def mask(self, xy, derivatives: int = 0):
        """``w`` at ``xy`` (..., 2); with ``derivatives`` 1 or 2 also its gradient and Hessian."""
        x = np.asarray(xy, dtype=float)
        d = x[..., None, :] - self.centres  # (..., K, 2)
        b = self.a * np.exp(-0.5 * np.sum(d * d, axis=-1) / self.s2)  # (..., K)
        f = 1.0 - b
        w = np.prod(f, axis=-1)
        if derivatives == 0:
            return w
        grad_f = b[..., None] * d / self.s2  # -grad b
        g = grad_f / f[..., None]
        G = g.sum(axis=-2)
        gw = w[..., None] * G
        if derivatives == 1:
            return w, gw
        eye = np.eye(2)
        hess_f = -b[..., None, None] * (d[..., :, None] * d[..., None, :] / (self.s2 * self.s2) - eye / self.s2)
        inner = (G[..., :, None] * G[..., None, :] - np.einsum("...ki,...kj->...ij", g, g)
                 + np.sum(hess_f / f[..., None, None], axis=-3))
        return w, gw, w[..., None, None] * inner

    # -- the map interface -------------------------------------------------------------------
    def value(self, xy):
        v = self.residual.value(xy)
        if len(self.centres) == 0:
            return v
        return v * self.mask(xy)

    def gradient(self, xy):
        g = np.asarray(self.residual.gradient(xy), dtype=float)
        if len(self.centres) == 0:
            return g
        v = np.asarray(self.residual.value(xy), dtype=float)
        w, gw = self.mask(xy, 1)
        return g * w[..., None] + v[..., None] * gw

    def hessian(self, xy):
        H = np.asarray(self.residual.hessian(xy), dtype=float)
        if len(self.centres) == 0:
            return H
        v = np.asarray(self.residual.value(xy), dtype=float)
        g = np.asarray(self.residual.gradient(xy), dtype=float)
        w, gw, hw = self.mask(xy, 2)
        outer = g[..., :, None] * gw[..., None, :]
        return H * w[..., None, None] + outer + np.swapaxes(outer, -1, -2) + v[..., None, None] * hw

    def second_differences(self, xy, dx=None):
        sd = np.asarray(self.residual.second_differences(xy, dx), dtype=float)
        if len(self.centres) == 0:
            return sd
        v = np.asarray(self.residual.value(xy), dtype=float)
        g = np.asarray(self.residual.gradient(xy), dtype=float)
        w, gw, hw = self.mask(xy, 2)
        diag = np.stack([hw[..., 0, 0], hw[..., 1, 1]], -1)
        return sd * w[..., None] + 2.0 * g * gw + v[..., None] * diag

    def value_gradient_hessian(self, x):
        x = np.asarray(x, dtype=float).reshape(2)
        h, g, H = self.residual.value_gradient_hessian(x)
        if len(self.centres) == 0:
            return h, g, H
        w, gw, hw = self.mask(x, 2)
        w, gw, hw = float(w), np.asarray(gw), np.asarray(hw)
        outer = np.outer(g, gw)
        return float(h * w), g * w + h * gw, H * w + outer + outer.T + h * hw
