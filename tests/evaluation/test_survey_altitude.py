"""Issue 15: report.json's altitude flown over the survey (altitude per peak moves it)."""

import numpy as np
import pytest

from companion.evaluation.report import survey_altitude


def _ticks(n=400):
    t = np.arange(n) * 0.02
    target = 1.5 + 0.5 * (t > 4.0)  # a spiral at 2.0 m after one at 1.5 m
    flown = target - 0.01 * np.sin(t)  # within 1 cm of it
    pos = np.stack([t, 0 * t, -flown], 1)
    tgt = np.stack([t, 0 * t, -target], 1)
    return {"position": pos, "target_position": tgt, "surveying": np.ones(n)}


def test_the_altitude_flown_and_its_error_from_the_target():
    a = survey_altitude(_ticks())
    assert a["target_min_m"] == pytest.approx(1.5) and a["target_max_m"] == pytest.approx(2.0)
    assert 1.49 <= a["min_m"] <= 1.5 and 2.0 <= a["max_m"] <= 2.01
    assert a["error_max_m"] == pytest.approx(0.01, abs=1e-4) and 0 < a["error_rms_m"] < 0.01


def test_only_measured_survey_ticks_count():
    ticks = _ticks()
    ticks["position"][:50] = np.nan  # no pose yet
    ticks["surveying"][300:] = 0.0  # landing: not the survey
    a = survey_altitude(ticks)
    assert a["target_max_m"] == pytest.approx(2.0) and np.isfinite(a["error_rms_m"])
    ticks["surveying"][:] = 0.0
    assert survey_altitude(ticks) is None
