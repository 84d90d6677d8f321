"""Pure resampling of a raster at fractional pixel positions (numpy in, numpy out).

Pixel convention (GeoTIFF "PixelIsArea", GDAL's): pixel (row r, column c) covers
``[c, c+1] x [r, r+1]`` in pixel coordinates and its value belongs to its centre
``(c + 0.5, r + 0.5)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bilinear_at_pixels", "block_average"]


def bilinear_at_pixels(values: np.ndarray, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear interpolation between pixel centres at pixel coordinates ``(col, row)``.

    Returns ``(samples, inside)``: ``inside`` is True where the point lies within the hull of
    the pixel centres, or within half a pixel of it (there the edge pixels are repeated);
    ``samples`` is 0 where not inside.
    """
    v = np.asarray(values, float)
    h, w = v.shape
    u = np.asarray(col, float) - 0.5  # index space of pixel centres
    t = np.asarray(row, float) - 0.5
    inside = (u >= -0.5) & (u <= w - 0.5) & (t >= -0.5) & (t <= h - 0.5)
    u = np.clip(np.where(inside, u, 0.0), 0.0, w - 1.0)
    t = np.clip(np.where(inside, t, 0.0), 0.0, h - 1.0)
    c0 = np.minimum(np.floor(u).astype(np.intp), max(w - 2, 0))
    r0 = np.minimum(np.floor(t).astype(np.intp), max(h - 2, 0))
    c1 = np.minimum(c0 + 1, w - 1)
    r1 = np.minimum(r0 + 1, h - 1)
    fu = u - c0
    ft = t - r0
    top = v[r0, c0] * (1.0 - fu) + v[r0, c1] * fu
    bottom = v[r1, c0] * (1.0 - fu) + v[r1, c1] * fu
    out = top * (1.0 - ft) + bottom * ft
    return np.where(inside, out, 0.0), inside


def block_average(values: np.ndarray, k: int) -> np.ndarray:
    """Mean of each ``k x k`` block (the last partial blocks average what they have)."""
    v = np.asarray(values, float)
    if k <= 1:
        return v
    h, w = v.shape
    hb, wb = -(-h // k), -(-w // k)
    padded = np.full((hb * k, wb * k), np.nan)
    padded[:h, :w] = v
    return np.nanmean(padded.reshape(hb, k, wb, k), axis=(1, 3))
