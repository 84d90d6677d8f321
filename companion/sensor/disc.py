"""The disc footprint of radius ``r`` (SPEC §1: ``C(phi, r)``, the thesis's sensor)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Disc"]


class Disc:
    """Everything within ``radius`` m of the ground point, weight 1 (SPEC §1, eq. 1.2)."""

    def __init__(self, radius: float):
        r = float(radius)
        if not (math.isfinite(r) and r > 0):
            raise ValueError(f"sensor radius must be a positive number of metres, got {radius!r}")
        self.radius = r

    def __repr__(self) -> str:
        return f"Disc({self.radius!r})"

    def __eq__(self, other) -> bool:
        return isinstance(other, Disc) and other.radius == self.radius

    def __hash__(self) -> int:
        return hash(("Disc", self.radius))

    @property
    def reach(self) -> float:
        return self.radius

    @property
    def swath(self) -> float:
        """Flying straight the disc sweeps a strip ``2 r`` wide."""
        return 2.0 * self.radius

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    def weights(self, d_north, d_east, edge: float) -> np.ndarray:
        """SPEC §1 anti-aliasing: a cell on the rim counts the share of it inside the disc, to
        first order, ``clip((r - d) / edge + 1/2, 0, 1)`` at centre distance ``d``."""
        d = np.sqrt(d_north**2 + d_east**2)
        return np.clip((self.radius - d) / edge + 0.5, 0.0, 1.0)

    def swept(self, d_north, d_east, segment) -> np.ndarray:
        """Points within ``r`` of the segment from the origin to ``segment``: a capsule.
        ``segment`` is (2,) or, for a batch, (..., 2) broadcasting with the offsets."""
        seg = np.asarray(segment, dtype=float)
        r2 = self.radius * self.radius * (1.0 + 1e-9)
        if seg.ndim == 1:
            L2 = float(seg @ seg)
            dn, de = d_north, d_east
            if L2 > 0:
                tt = np.clip((dn * seg[0] + de * seg[1]) / L2, 0.0, 1.0)
                dn = dn - tt * seg[0]
                de = de - tt * seg[1]
            return dn * dn + de * de <= r2
        sn, se = seg[..., 0], seg[..., 1]
        L2 = np.array([float(g @ g) for g in seg.reshape(-1, 2)]).reshape(seg.shape[:-1])
        safe = np.where(L2 > 0, L2, 1.0)
        tt = np.where(L2 > 0, np.clip((d_north * sn + d_east * se) / safe, 0.0, 1.0), 0.0)
        dn = d_north - tt * sn
        de = d_east - tt * se
        return dn * dn + de * de <= r2
