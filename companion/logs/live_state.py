"""What a flight looks like so far, kept by the log's consumer thread (issue 16).

``FlightTracker`` takes the tick rows the MCAP/live writer already turns into messages (never
the control thread) and keeps: the phase the ticks show, survey time, the tracking error now
and the RMSE so far (over the survey from the first convergence, ``||e|| <= 0.1 m``, as the
report's), the waypoints so far, failsafes, and the coverage of the current map (SPEC §1: the
union of the footprints of the flown survey path) with its residual ``h (1 - c)``.
``snapshot()`` is a frozen ``LiveState``, replaced whole (a reader in another thread — the
status line — sees one consistent state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.evaluation.metrics import CoverageRaster

__all__ = ["LiveState", "FlightTracker", "CONVERGED_M"]

CONVERGED_M = 0.1  # as companion.evaluation.report.CONVERGED_M


@dataclass(frozen=True)
class LiveState:
    t: float | None = None  # vehicle time of the last tick (s)
    phase: str = "ground"  # ground | airborne | handover | survey (from the tick flags)
    survey_time_s: float = 0.0
    survey_left_s: float | None = None
    waypoints: int = 0
    error_m: float | None = None
    rmse_m: float | None = None
    score: float | None = None  # covered share of the current map
    score_total: float | None = None  # eq. 1.2: sum over the maps flown so far
    maps: int = 0
    failsafes: int = 0
    last_failsafe: str | None = None
    last_event: str | None = None


def tick_phase(airborne: float, streaming: float, surveying: float) -> str:
    if surveying > 0.5:
        return "survey"
    if streaming > 0.5:
        return "handover"
    return "airborne" if airborne > 0.5 else "ground"


class FlightTracker:
    """See the module docstring. ``sensor`` is the footprint radius (m) or a ``Footprint``;
    ``duration_s`` the planned survey time (None: unknown)."""

    def __init__(self, sensor=1.0, duration_s: float | None = None) -> None:
        self.sensor = sensor
        self.duration_s = duration_s
        self.raster: CoverageRaster | None = None
        self._past_score = 0.0  # sum of the scores of the maps before the current one
        self._sq = 0.0
        self._n = 0
        self._converged = False
        self._survey_t0: float | None = None
        self._survey_t1 = 0.0  # the last survey tick's time
        self._last_xy = None
        self._state = LiveState()

    def snapshot(self) -> LiveState:
        return self._state

    def _set(self, **kw) -> None:
        self._state = LiveState(**{**self._state.__dict__, **kw})

    def new_map(self, umap) -> None:
        if self.raster is not None:
            self._past_score += self.raster.covered_fraction()
        try:
            self.raster = CoverageRaster(umap, self.sensor)
        except ValueError:  # a map the score cannot be computed on (zero mass): no score
            self.raster = None
        self._last_xy = None
        self._set(maps=self._state.maps + 1)

    def waypoint(self) -> None:
        self._set(waypoints=self._state.waypoints + 1)

    def event(self, kind: str, message: str) -> None:
        if kind == "failsafe":
            self._set(failsafes=self._state.failsafes + 1, last_failsafe=message, last_event=message)
        elif kind == "phase":
            self._set(last_event=message)

    def rows(self, t, position, airborne, streaming, surveying, error) -> None:
        """A batch of ticks (arrays of the columns): updates the state once."""
        t = np.asarray(t)
        if t.size == 0:
            return
        surv = np.asarray(surveying) > 0.5
        err = np.asarray(error)
        if surv.any():
            if self._survey_t0 is None:
                self._survey_t0 = float(t[surv][0])
            self._survey_t1 = float(t[surv][-1])
            e = err[surv]
            if not self._converged:
                ok = np.flatnonzero(e <= CONVERGED_M)
                e = e[ok[0]:] if ok.size else e[:0]
                self._converged = bool(ok.size)
            self._sq += float(np.sum(e * e))
            self._n += int(e.size)
            if self.raster is not None:
                xy = np.asarray(position)[surv, :2]
                if self._last_xy is not None:
                    xy = np.vstack([self._last_xy, xy])
                self.raster.stamp_path(xy if len(xy) > 1 else np.vstack([xy, xy]))
                self._last_xy = xy[-1]
        else:
            self._last_xy = None
        survey_t = 0.0 if self._survey_t0 is None else self._survey_t1 - self._survey_t0
        left = None if self.duration_s is None or self._survey_t0 is None else max(0.0, self.duration_s - survey_t)
        score = None if self.raster is None else self.raster.covered_fraction()
        self._set(t=float(t[-1]), phase=tick_phase(float(np.asarray(airborne)[-1]), float(np.asarray(streaming)[-1]),
                                                   float(surv[-1])),
                  survey_time_s=survey_t, survey_left_s=left,
                  error_m=float(err[-1]) if np.asarray(streaming)[-1] > 0.5 else None,
                  rmse_m=math.sqrt(self._sq / self._n) if self._n else None,
                  score=score, score_total=None if score is None else self._past_score + score)

    def residual(self):
        """(values [north, east], origin (n, e), cell (n, e)) of ``h (1 - c)``, or None."""
        r = self.raster
        if r is None:
            return None
        return r.density * (1.0 - r.coverage), (r.bounds[0], r.bounds[2]), (r.cell_north, r.cell_east)
