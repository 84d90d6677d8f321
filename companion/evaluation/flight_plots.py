"""The thesis's flight figures from a flight log (compare its Fig. 3.12–3.21).

* ``top_view.png``  — the map as a heatmap, the desired path (virtual target), the flown
  path and the waypoints coloured by planner state;
* ``error.png``     — the position error ``||p - p_d(gamma)||`` against time;
* ``speed.png``     — the horizontal speed and the desired speed against time;
* ``thrust.png``    — commanded thrust, hover-thrust estimate and altitude against time;
* ``gaps.png``      — the time between consecutive setpoints (vehicle time, and wall time when
  logged) against time, with issue 13's limits of 1.5 and 3 pose periods.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from companion.logs.record import FlightRecord  # noqa: E402

__all__ = ["plot_flight", "STATE_COLOURS"]

STATE_COLOURS = {
    "START": "white",
    "FIXED": "tab:orange",
    "GLOBAL": "tab:blue",
    "LOCAL": "tab:green",
    "SPIRAL_FIT": "tab:purple",
    "SPIRAL": "tab:red",
}


def _survey_mask(t: dict) -> np.ndarray:
    return t["surveying"] > 0.5


def plot_flight(record: FlightRecord, out_dir: Path) -> list[Path]:
    """Write the flight figures into ``out_dir``; returns their paths."""
    out_dir = Path(out_dir)
    t = record.ticks
    paths = []
    if len(t["t"]) == 0:
        return paths
    time = t["t"] - t["t"][0]
    survey = _survey_mask(t)
    on = t["streaming"] > 0.5  # ticks answered with a setpoint

    fig, ax = plt.subplots(figsize=(7, 6))
    if record.maps:
        _, grid, means = record.maps[-1]
        b = grid.bounds
        # x = north, y = east, as in `companion plan` and the thesis's figures
        ax.imshow(grid.values.T, origin="lower", extent=(b[0], b[1], b[2], b[3]), cmap="viridis", alpha=0.85)
        if means is not None and len(means):
            ax.scatter(means[:, 0], means[:, 1], marker="x", c="k", s=30, label="Gaussian means")
    pos, tgt = t["position"], t["target_position"]
    ax.plot(tgt[survey, 0], tgt[survey, 1], "w--" if record.maps else "k--", lw=1.2, label="desired path")
    ax.plot(pos[:, 0], pos[:, 1], "r-", lw=1.0, label="flown path")
    for state, colour in STATE_COLOURS.items():
        pts = [(w[0], w[1]) for w in record.waypoints if w[3] == state]
        if pts:
            p = np.array(pts)
            ax.scatter(p[:, 0], p[:, 1], s=12, c=colour, edgecolors="k", linewidths=0.3, label=state.lower(), zorder=3)
    ax.set_xlabel("x = north (m)")
    ax.set_ylabel("y = east (m)")
    ax.set_aspect("equal")
    ax.set_title("top view: desired and flown path")
    ax.legend(loc="upper right", fontsize=7)
    paths.append(_save(fig, out_dir / "top_view.png"))

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(time[on], t["position_error"][on], lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("||p - p_d|| (m)")
    ax.set_title("position error")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out_dir / "error.png"))

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(time, np.linalg.norm(t["velocity"][:, :2], axis=1), lw=0.8, label="speed")
    ax.plot(time[on], np.linalg.norm(t["target_velocity"][on, :2], axis=1), lw=0.8, label="desired speed")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("m/s")
    ax.set_title("horizontal speed")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out_dir / "speed.png"))

    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(time[on], t["thrust"][on], lw=0.8, label="thrust command")
    ax.plot(time[on], t["hover_thrust"][on], lw=0.8, label="hover thrust estimate")
    ax.plot(time, -t["position"][:, 2], lw=0.8, label="altitude (m)")
    ax.set_xlabel("time (s)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title("thrust and altitude")
    paths.append(_save(fig, out_dir / "thrust.png"))
    paths.append(_plot_gaps(t, time, out_dir / "gaps.png"))
    return paths


def _plot_gaps(t: dict, time: np.ndarray, path: Path) -> Path:
    on = t["streaming"] > 0.5
    pairs = np.flatnonzero(on[:-1] & on[1:])
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(time[pairs + 1], 1e3 * np.diff(t["t"])[pairs], ".", ms=2, label="vehicle time")
    sent = t["sent_wall_s"]
    stamped = pairs[(sent[pairs] > 0) & (sent[pairs + 1] > 0)]
    if stamped.size:
        ax.plot(time[stamped + 1], 1e3 * np.diff(sent)[stamped], ".", ms=2, label="wall time")
    if len(t["t"]) > 1:
        period = float(np.median(np.diff(t["t"])))
        for k, style in ((1.5, "--"), (3.0, ":")):
            ax.axhline(1e3 * k * period, color="k", ls=style, lw=0.8, label=f"{k:g} pose periods")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("setpoint gap (ms)")
    ax.set_title("time between consecutive setpoints")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
