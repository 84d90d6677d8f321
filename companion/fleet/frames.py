"""A fleet member's own frame (issue 18, third pass): every member flies in the local NED frame
of its own home, which ``FleetConfig.home_ned`` places in the fleet's shared frame (the frame
of the messages, ``FleetNode``). A map given in the shared frame (NED metres, not
georeferenced) is moved into the member's frame here: ``x_member = x_shared - home``."""

from __future__ import annotations

import numpy as np

from companion.maps.grid import GridMap
from companion.maps.mixture import GaussianMixture

__all__ = ["to_member_frame"]


def to_member_frame(umap, home_ned):
    """``umap`` (a ``GaussianMixture`` or ``GridMap`` in the shared frame) in the frame whose
    origin is ``home_ned`` (north, east[, down]); ``umap`` itself for a zero home. Another map
    kind: ``ValueError``."""
    h = np.asarray(home_ned, dtype=float).reshape(-1)[:2]
    if not np.any(h):
        return umap
    if isinstance(umap, GaussianMixture):
        b = umap.bounds
        moved = GaussianMixture(umap.weights, np.asarray(umap.means) - h, umap.covariances,
                                (b[0] - h[0], b[1] - h[0], b[2] - h[1], b[3] - h[1]))
    elif isinstance(umap, GridMap):
        moved = GridMap(umap.values, np.asarray(umap.origin) - h, umap.resolution)
    else:
        raise ValueError(f"fleet.home_ned: a {type(umap).__name__} map cannot be moved into the member's frame "
                         "(give a Gaussian mixture or a grid, or a georeferenced map placed from the vehicle's home)")
    moved.version = umap.version  # the publisher's number stays the fleet's
    return moved
