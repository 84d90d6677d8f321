"""What the shipped Foxglove layout shows, drawn with matplotlib from a real flight's MCAP (issue 16).

    python benchmarks/live_layout.py RUN_DIR [--out docs/live_layout.png]

Foxglove cannot run here, so this reads ``RUN_DIR/flight.mcap`` (the channels ``companion run
--live`` serves) with the ``mcap`` reader — JSON channels as JSON, ours in protobuf with ``companion.logs.tick_wire``,
Foxglove's protobuf messages with ``testkit.protobuf_wire`` — and draws each panel of ``companion layout`` as it looks at
the end of the flight: the 3D view (map grid, flown path, planned spline, waypoints, pose,
footprint), the top view of the residual map, the plots (tracking error and RMSE, score,
thrust), the phase transitions and the event log. A faithful sketch, not a screenshot.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mcap.reader import make_reader  # noqa: E402

from companion.logs.tick_wire import SETPOINT, TRACKING_ERROR, decode_ticks  # noqa: E402
from testkit.protobuf_wire import fields, grid, pose, scene_cylinders, scene_lines  # noqa: E402

PROTOBUF = {"/companion/tick": decode_ticks, "/setpoint": SETPOINT.decode, "/tracking/error": TRACKING_ERROR.decode}


def read(path: Path) -> dict:
    d: dict = {"tick": [], "score": [], "phase": [], "events": [], "setpoint": [], "error": []}
    with open(path, "rb") as f:
        for _s, c, m in make_reader(f).iter_messages(log_time_order=True):
            t = m.log_time / 1e9
            if c.topic in ("/companion/tick", "/score", "/mission/phase", "/setpoint", "/tracking/error"):
                key = {"/companion/tick": "tick", "/score": "score", "/mission/phase": "phase",
                       "/setpoint": "setpoint", "/tracking/error": "error"}[c.topic]
                d[key].append((t, PROTOBUF[c.topic](m.data) if c.topic in PROTOBUF else json.loads(m.data)))
            elif c.topic in ("/map", "/map/residual"):
                d[c.topic] = grid(m.data)
            elif c.topic in ("/planner/spline", "/planner/waypoints"):
                d[c.topic] = scene_lines(m.data)[0][1]
            elif c.topic == "/vehicle/path":
                d.setdefault("path", []).append(scene_lines(m.data)[0][1])
            elif c.topic == "/sensor/footprint":
                d["footprint"] = scene_cylinders(m.data)[0]
            elif c.topic == "/vehicle/pose":
                d["pose"] = pose(fields(m.data)[3][0])
            elif c.topic == "/events":
                f_ = fields(m.data)
                d["events"].append((t, f_[3][0].decode() if 3 in f_ else "", f_[4][0].decode() if 4 in f_ else ""))  # message, name
    return d


def _grid_extent(g: dict):
    rows, cols = g["values"].shape  # rows along y (east), columns along x (north)
    n0, e0 = g["origin"]
    return n0, n0 + cols * g["cell"][0], e0, e0 + rows * g["cell"][1]


def draw(d: dict, out: Path, title: str) -> None:
    fig = plt.figure(figsize=(17, 9.5))
    gs = fig.add_gridspec(6, 6, hspace=0.9, wspace=0.5)
    path = np.vstack(d["path"])
    spline, wps = d["/planner/spline"], d["/planner/waypoints"]
    # 3D: pose, path, plan, map (world frame: x east, y north, z up)
    ax = fig.add_subplot(gs[0:4, 0:2], projection="3d")
    g = d["/map"]
    n0, n1, e0, e1 = _grid_extent(g)
    v = g["values"][::8, ::8]
    E, N = np.meshgrid(np.linspace(e0, e1, v.shape[0]), np.linspace(n0, n1, v.shape[1]), indexing="ij")
    ax.plot_surface(E, N, np.zeros_like(E), facecolors=plt.cm.turbo(v / v.max()), shade=False, alpha=0.8,
                    rstride=1, cstride=1, linewidth=0)
    ax.plot(path[:, 1], path[:, 0], -path[:, 2], color="red", lw=1.5, label="/vehicle/path")
    ax.plot(spline[:, 1], spline[:, 0], -spline[:, 2], color="limegreen", lw=1, label="/planner/spline")
    ax.plot(wps[:, 1], wps[:, 0], -wps[:, 2], "o", color="white", mec="k", ms=3, label="/planner/waypoints")
    (pn, pe, pd), _q = d["pose"]
    ax.scatter([pe], [pn], [-pd], color="red", s=40, marker="^", label="/vehicle/pose")
    ax.set_title("3D: pose, path, plan, map", fontsize=10)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("up (m)")
    ax.set_zlim(0, max(2.0, -path[:, 2].max() * 1.5))
    ax.view_init(elev=35, azim=-135)
    ax.legend(fontsize=7, loc="upper left")
    # top view: residual map, path, footprint
    ax = fig.add_subplot(gs[0:4, 2:4])
    r = d.get("/map/residual", g)
    n0, n1, e0, e1 = _grid_extent(r)
    ax.imshow(r["values"].T, origin="lower", extent=(e0, e1, n0, n1), cmap="turbo", aspect="equal")
    ax.plot(path[:, 1], path[:, 0], color="red", lw=1)
    ax.plot(spline[:, 1], spline[:, 0], color="limegreen", lw=0.8)
    ax.plot(wps[:, 1], wps[:, 0], "o", color="white", mec="k", ms=3)
    (fn, fe, _), size = d["footprint"]
    ax.add_patch(plt.Circle((fe, fn), size[0] / 2, color="cyan", alpha=0.4))
    ax.set_title("top view: /map/residual, path, footprint", fontsize=10)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    # plots
    t_err = [t for t, _ in d["error"]]
    plots = [("tracking error (m)", [(t_err, [m["position_error"] for _, m in d["error"]], "error now"),
                                     ([t for t, _ in d["score"]], [m.get("rmse_m", np.nan) for _, m in d["score"]], "RMSE so far")]),
             ("surveillance score", [([t for t, _ in d["score"]], [m.get("score_total", np.nan) for _, m in d["score"]], "score (eq. 1.2)"),
                                     ([t for t, _ in d["score"]], [m.get("score", np.nan) for _, m in d["score"]], "current map")]),
             ("thrust", [([t for t, _ in d["setpoint"]], [m["thrust"] for _, m in d["setpoint"]], "thrust"),
                         ([t for t, _ in d["setpoint"]], [m["hover_thrust"] for _, m in d["setpoint"]], "hover")])]
    for k, (name, series) in enumerate(plots):
        rows = ((0, 2), (2, 4), (4, 5))[k]
        ax = fig.add_subplot(gs[rows[0]:rows[1], 4:6])
        for x, y, label in series:
            ax.plot(x, y, lw=0.8, label=label)
        ax.set_title(name, fontsize=10)
        ax.legend(fontsize=7)
        ax.tick_params(labelsize=7)
    # phase (state transitions)
    ax = fig.add_subplot(gs[5, 4:6])
    names = ["ground", "airborne", "handover", "survey"]
    ph = d["phase"]
    t_end = d["tick"][-1][0] if d["tick"] else ph[-1][0]
    for (t0, m), (t1, _) in zip(ph, ph[1:] + [(t_end, None)]):
        ax.barh(0, t1 - t0, left=t0, color=plt.cm.tab10(names.index(m["phase"]) if m["phase"] in names else 9))
        if t1 - t0 > 0.05 * t_end:
            ax.text(t0 + (t1 - t0) / 2, 0, m["phase"], ha="center", va="center", fontsize=7)
    ax.set_yticks([])
    ax.set_title("phase (/mission/phase)", fontsize=10)
    ax.set_xlabel("vehicle time (s)", fontsize=8)
    ax.tick_params(labelsize=7)
    # event log
    ax = fig.add_subplot(gs[4:6, 0:4])
    ax.axis("off")
    lines = [f"{t:7.2f}  {kind:<9} {msg[:110]}" for t, msg, kind in d["events"][-14:]]
    ax.text(0.0, 1.0, "events and failsafes (/events)\n" + "\n".join(lines), va="top", family="monospace", fontsize=7)
    fig.suptitle(title, fontsize=11)
    fig.savefig(out, dpi=80, bbox_inches="tight")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dir", type=Path)
    p.add_argument("--out", type=Path, default=Path("docs/live_layout.png"))
    a = p.parse_args()
    d = read(a.run_dir / "flight.mcap")
    draw(d, a.out, f"what `companion layout` shows, drawn from {a.run_dir.name}/flight.mcap (matplotlib sketch of the Foxglove panels)")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
