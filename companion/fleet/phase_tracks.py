"""The fleet's separation per phase of flight (issue 18, sixth pass), from the members' logs.

Each member's track is every ``LOCAL_POSITION_NED`` its ``flight.tlog`` holds (the tlog's
stamp: the wall clock the companion received it on, shared by the members on one machine), so
the take-off and the landing, which the autopilot flies and the ticks do not log as streamed,
are in it; its phase at each sample comes from the flight log's ``phase`` events (their wall
time): ``takeoff`` (from the arming to the transit or the survey; the hand-over's hover
included), ``transit`` (to the survey's start), ``survey``, ``after_survey`` (from the survey's
end to the landing command: the path flown out, the move to a landing point, a hold) and
``landing`` (to the touchdown). A member is *airborne* more than ``AIRBORNE_M`` above its home.
For every pair, on a common 0.02 s wall grid, a sample counts for a phase when either member
is in it, both airborne; ``over_ground`` is the pairs with exactly one airborne (a member
climbing or descending next to one on the ground).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

__all__ = ["PHASES", "AIRBORNE_M", "read_tlog_positions", "phase_codes", "phase_separations", "on_common_clock",
           "member_track", "phase_lines"]

PHASES = ("takeoff", "transit", "survey", "after_survey", "landing")
AIRBORNE_M = 0.2
_STARTS = (("arming and taking off", "takeoff"), ("transit to the start", "transit"),
           ("survey for up to", "survey"), ("survey ended", "after_survey"), ("landing", "landing"),
           ("landed and disarmed", None))


def read_tlog_positions(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(wall s (n,), local NED (n, 3)) of every ``LOCAL_POSITION_NED`` in the tlog at ``path``."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), notimestamps=False)
    t, p = [], []
    try:
        while (m := conn.recv_match(type="LOCAL_POSITION_NED")) is not None:
            t.append(float(m._timestamp))
            p.append((float(m.x), float(m.y), float(m.z)))
    finally:
        conn.close()
    return np.asarray(t, dtype=float), np.asarray(p, dtype=float).reshape(-1, 3)


def phase_codes(events, wall) -> np.ndarray:
    """Index into ``PHASES`` of each wall time (``-1``: on the ground before or after), from the
    flight log's phase events (``message``, ``wall_time``)."""
    marks = []
    for e in events:
        if e.get("kind") != "phase" or not isinstance(e.get("wall_time"), (int, float)):
            continue
        msg = str(e.get("message", ""))
        for prefix, phase in _STARTS:
            if msg == prefix or (prefix != "landing" and msg.startswith(prefix)):
                marks.append((float(e["wall_time"]), -1 if phase is None else PHASES.index(phase)))
                break
    codes = np.full(len(wall), -1, dtype=int)
    for t, code in sorted(marks):
        codes[np.asarray(wall) >= t] = code
    return codes


def on_common_clock(ta, pa, tb, pb, step_s: float = 0.02):
    """Two members' positions ``pa`` (n, 3) at times ``ta`` and ``pb`` at ``tb`` resampled on one
    clock every ``step_s`` over the time both cover: ``(grid, qa, qb)``, or None without overlap."""
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    if not hi > lo:
        return None
    grid = np.arange(lo, hi, step_s)
    qa = np.stack([np.interp(grid, ta, pa[:, k]) for k in range(3)], -1)
    qb = np.stack([np.interp(grid, tb, pb[:, k]) for k in range(3)], -1)
    return grid, qa, qb


def phase_separations(tracks: dict) -> dict:
    """{phase: {min_horizontal_m, min_3d_m, pair}} and ``over_ground`` from ``tracks`` {id:
    (wall (n,), shared-frame NED (n, 3), phase codes (n,), airborne (n,) bool)}."""
    out = {ph: {"min_horizontal_m": None, "min_3d_m": None, "pair": None} for ph in (*PHASES, "airborne", "over_ground")}

    def keep(key, dh, d3, pair):
        if len(dh) == 0:
            return
        slot = out[key]
        k = int(np.argmin(dh))
        if slot["min_horizontal_m"] is None or dh[k] < slot["min_horizontal_m"]:
            slot["min_horizontal_m"], slot["pair"] = float(dh[k]), list(pair)
        m3 = float(np.min(d3))
        if slot["min_3d_m"] is None or m3 < slot["min_3d_m"]:
            slot["min_3d_m"] = m3

    keys = sorted(tracks)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            (ta, pa, ca, fa), (tb, pb, cb, fb) = tracks[a], tracks[b]
            if len(ta) < 2 or len(tb) < 2:
                continue
            common = on_common_clock(ta, pa, tb, pb)
            if common is None:
                continue
            grid, qa, qb = common
            ia = np.clip(np.searchsorted(ta, grid, side="right") - 1, 0, len(ta) - 1)
            ib = np.clip(np.searchsorted(tb, grid, side="right") - 1, 0, len(tb) - 1)
            pha, phb, aira, airb = ca[ia], cb[ib], fa[ia], fb[ib]
            dh = np.hypot(qa[:, 0] - qb[:, 0], qa[:, 1] - qb[:, 1])
            d3 = np.hypot(dh, qa[:, 2] - qb[:, 2])
            both = aira & airb
            keep("airborne", dh[both], d3[both], (a, b))
            for code, ph in enumerate(PHASES):
                sel = both & ((pha == code) | (phb == code))
                keep(ph, dh[sel], d3[sel], (a, b))
            one = aira ^ airb
            keep("over_ground", dh[one], d3[one], (a, b))
    return out


def member_track(log_dir: Path, events, home) -> tuple | None:
    """The member's (wall, shared NED, phase codes, airborne) from ``log_dir/flight.tlog``, or None."""
    path = Path(log_dir) / "flight.tlog"
    if not path.is_file():
        return None
    wall, ned = read_tlog_positions(path)
    if len(wall) < 2:
        return None
    order = np.argsort(wall, kind="stable")
    wall, ned = wall[order], ned[order]
    codes = phase_codes(events, wall)
    airborne = (-ned[:, 2] > AIRBORNE_M) & (codes >= 0)
    return wall, ned + np.asarray(home, dtype=float).reshape(3), codes, airborne


def phase_lines(fleet: dict) -> list[str]:
    """The per-phase minima of a fleet report's ``phases`` as lines for a terminal."""
    def f(x) -> str:
        return "n/a" if x is None or not math.isfinite(x) else f"{x:.2f} m"

    out = []
    for ph, s in (fleet.get("phases") or {}).items():
        pair = s.get("pair")
        out.append(f"  {ph}: min horizontal {f(s.get('min_horizontal_m'))}, min 3-D {f(s.get('min_3d_m'))}"
                   + (f" (members {pair[0]} and {pair[1]})" if pair else ""))
    return out
