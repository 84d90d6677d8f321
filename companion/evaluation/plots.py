"""Figures in the thesis's style (matplotlib, Agg backend). One named function per figure.

``plot_plan``: the plan of ``companion plan`` (compare Fig. 3.18 and 3.20): the map as a
heatmap, Gaussian means and local maxima marked, waypoints coloured by state, the uniform
cubic B-spline path through them (SPEC §6), the spiral ellipses, and the score curve.
Axes: horizontal = north (x), vertical = east (y), in metres, as the thesis plots (x1, x2).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

__all__ = ["plot_plan", "bspline_path", "STATE_COLORS"]

STATE_COLORS = {"GLOBAL": "tab:cyan", "LOCAL": "tab:orange", "SPIRAL_FIT": "magenta", "SPIRAL": "tab:green"}

# Eq. 3.12 basis matrix (times 1/6), SPEC §6.
_M = np.array([[-1.0, 3.0, -3.0, 1.0], [3.0, -6.0, 3.0, 0.0], [-3.0, 0.0, 3.0, 0.0], [1.0, 4.0, 1.0, 0.0]]) / 6.0


def bspline_path(points, samples_per_segment: int = 12) -> np.ndarray:
    """SPEC §6: the uniform cubic B-spline with the waypoints as control points, the first
    entered 3 times, sampled ``samples_per_segment`` times per segment; shape (n, 2)."""
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    if P.shape[0] < 2:
        return P.copy()
    P = np.concatenate([P[:1], P[:1], P], axis=0)
    t = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
    T = np.stack([t**3, t**2, t, np.ones_like(t)], axis=1) @ _M  # (s, 4)
    segs = [T @ P[i : i + 4] for i in range(P.shape[0] - 3)]
    last = np.array([1.0, 1.0, 1.0, 1.0]) @ _M @ P[-4:]
    return np.concatenate(segs + [last[None]], axis=0)


def _map_image(umap, n: int = 300):
    b = umap.bounds
    north = np.linspace(b[0], b[1], n)
    east = np.linspace(b[2], b[3], n)
    nn, ee = np.meshgrid(north, east, indexing="ij")
    return np.asarray(umap.value(np.stack([nn, ee], -1)), dtype=float), b


def _gaussian_means(umap):
    for m in (umap, getattr(umap, "source", None)):
        means = getattr(m, "means", None)
        if means is not None:
            return np.asarray(means, dtype=float).reshape(-1, 2)
    return None


def plot_plan(
    umap,
    waypoints_xy,
    states,
    out_path,
    *,
    spirals=(),
    maxima=None,
    score_lengths=None,
    scores=None,
    title: str | None = None,
) -> Path:
    """Write the plan figure to ``out_path`` (PNG) and return the path.

    ``waypoints_xy`` (N, 2) (north, east) with ``states`` (N,) names; ``spirals`` a sequence of
    ``(ClvSpiral, gamma_reached)``; ``maxima`` (M, 2) local maxima; ``score_lengths`` and
    ``scores`` (dict name -> array) draw the score curve in a second panel.
    """
    P = np.asarray(waypoints_xy, dtype=float).reshape(-1, 2)
    states = list(states)
    with_curve = scores is not None and score_lengths is not None
    fig, axes = plt.subplots(1, 2 if with_curve else 1, figsize=(13 if with_curve else 7.5, 6.2), squeeze=False)
    ax = axes[0, 0]
    img, b = _map_image(umap)
    # rows of img run along north = horizontal axis: transpose for imshow (rows = vertical)
    hm = ax.imshow(img.T, origin="lower", extent=(b[0], b[1], b[2], b[3]), cmap="viridis", aspect="equal")
    fig.colorbar(hm, ax=ax, fraction=0.046, pad=0.04, label="uncertainty h")
    path = bspline_path(P)
    if path.shape[0] > 1:
        ax.plot(path[:, 0], path[:, 1], "-", color="white", lw=1.2, alpha=0.9, label="B-spline path")
    for sp, gamma in spirals:
        ra, rb = sp.semi_axes_at(max(gamma, 1))
        ax.add_patch(
            Ellipse(sp.center, 2 * ra, 2 * rb, angle=np.degrees(sp.shape.alpha), fill=False, ec="red", lw=1.0, ls="--")
        )
    for state, color in STATE_COLORS.items():
        sel = np.array([s == state for s in states], dtype=bool)
        if sel.any():
            ax.scatter(P[sel, 0], P[sel, 1], s=14 if state != "SPIRAL_FIT" else 40, c=color, label=state, zorder=3)
    if P.shape[0]:
        ax.scatter(P[:1, 0], P[:1, 1], marker="s", s=60, c="white", edgecolors="k", label="start", zorder=4)
    means = _gaussian_means(umap)
    if means is not None:
        ax.scatter(means[:, 0], means[:, 1], marker="x", s=40, c="white", label="Gaussian means", zorder=4)
    if maxima is not None and len(maxima):
        M = np.asarray(maxima, dtype=float).reshape(-1, 2)
        ax.scatter(M[:, 0], M[:, 1], marker="*", s=90, c="red", edgecolors="k", label="local maxima", zorder=4)
    ax.set_xlim(b[0], b[1])
    ax.set_ylim(b[2], b[3])
    ax.set_xlabel("x = north (m)")
    ax.set_ylabel("y = east (m)")
    ax.set_title(title or "waypoints over the uncertainty map")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.7)
    if with_curve:
        ax2 = axes[0, 1]
        for name, vals in scores.items():
            ax2.plot(score_lengths, vals, label=name)
        ax2.set_xlabel("path length (m)")
        ax2.set_ylabel("covered fraction of the map's mass")
        ax2.set_ylim(0, 1)
        ax2.grid(True, alpha=0.3)
        ax2.legend(loc="lower right", fontsize=8)
        ax2.set_title("surveillance score")
    fig.tight_layout()
    out = Path(out_path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
