"""``footprints.png`` (issue 15): the sensor's footprints flown over the map.

The map as a heatmap (horizontal = north, vertical = east, as ``plots.plot_plan``), the
flown track, and the ground footprint seen from a subsample of the poses: a camera's
quadrilateral (``Camera.ground_quad`` at the pose's altitude and attitude), a disc or range
sensor's circle (shaded by its detection probability at that pose).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from companion.sensor import Camera, PoseSensor, as_footprint, footprint_at, rpy_from_quaternion  # noqa: E402

__all__ = ["plot_footprints", "pose_rows"]


def pose_rows(poses) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions NED (N, 3), roll/pitch/yaw (N, 3) and speeds (N,) from ``poses`` (N, 6):
    ``n, e, d, roll, pitch, yaw`` (rad), (N, 7): ``n, e, d, qw, qx, qy, qz``, or either with a
    last column of ground speed (m/s; default 0)."""
    P = np.asarray(poses, dtype=float)
    if P.ndim != 2 or P.shape[1] not in (6, 7, 8) or len(P) == 0:
        raise ValueError(f"poses must be (N, 6|7|8) rows of n, e, d and an attitude, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError("poses must be finite")
    quat = P.shape[1] == 8 or (P.shape[1] == 7 and np.allclose(np.linalg.norm(P[:, 3:7], axis=1), 1.0, atol=1e-3))
    if quat:
        rpy, speed = rpy_from_quaternion(P[:, 3:7]), (P[:, 7] if P.shape[1] == 8 else np.zeros(len(P)))
    else:
        rpy, speed = P[:, 3:6], (P[:, 6] if P.shape[1] == 7 else np.zeros(len(P)))
    return P[:, :3], rpy, speed


def _patch(sensor, pos, rpy, speed):
    h = float(-pos[2])
    if isinstance(sensor, Camera):
        quad = sensor.ground_quad(h, rpy) + pos[:2]
        return Polygon(quad[:, [0, 1]], closed=True, fill=True, alpha=0.18, ec="tab:red", fc="tab:red", lw=0.8)
    fp = footprint_at(sensor, h, rpy, speed) if isinstance(sensor, PoseSensor) else as_footprint(sensor)
    p = float(fp.weights(np.zeros(1), np.zeros(1), 1e-6)[0])
    return Circle((pos[0], pos[1]), fp.reach, fill=True, alpha=0.08 + 0.2 * p, ec="tab:red", fc="tab:red", lw=0.8)


def plot_footprints(umap, poses, sensor, path, max_footprints: int = 60, plan_xy=None) -> Path:
    """Draw the map, the track of ``poses`` (see ``pose_rows``; altitude ``-d``) and the
    footprints of ``sensor`` (a ``companion.sensor`` model or a radius) from at most
    ``max_footprints`` evenly spaced poses (those at or below the ground are skipped), and
    the planned ``plan_xy`` (M, 2) if given; writes the PNG to ``path`` and returns it."""
    pos, rpy, speed = pose_rows(poses)
    b = umap.bounds
    n = np.linspace(b[0], b[1], 160)
    e = np.linspace(b[2], b[3], 160)
    nn, ee = np.meshgrid(n, e, indexing="ij")
    values = np.asarray(umap.value(np.stack([nn, ee], -1)), dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    im = ax.imshow(values.T, origin="lower", extent=(b[0], b[1], b[2], b[3]), cmap="viridis", aspect="equal")
    fig.colorbar(im, ax=ax, label="uncertainty h(x)")
    if plan_xy is not None:
        plan = np.asarray(plan_xy, dtype=float).reshape(-1, 2)
        ax.plot(plan[:, 0], plan[:, 1], "--", color="w", lw=0.8, label="plan")
    ax.plot(pos[:, 0], pos[:, 1], "-", color="tab:orange", lw=1.2, label="flown")
    idx = np.unique(np.linspace(0, len(pos) - 1, min(max_footprints, len(pos))).round().astype(int))
    drawn = 0
    for k in idx:
        if pos[k, 2] >= 0:
            continue
        ax.add_patch(_patch(sensor, pos[k], rpy[k], float(speed[k])))
        drawn += 1
    ax.set(xlim=(b[0], b[1]), ylim=(b[2], b[3]), xlabel="north (m)", ylabel="east (m)")
    ax.set_title(f"footprints flown ({drawn} of {len(pos)} poses)\n{sensor!r}", fontsize=8)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
