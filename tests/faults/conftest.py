"""Shared settings of the fault tests: short flights in lockstep through a fault proxy.

Speed 20x, not 50x: at 50x the stub's lockstep can lock several control ticks behind the
companion (setpoints in flight when lockstep engages each release a later wait; seen 0, 1, 7
and 9 ticks in identical flights), which makes the tracking RMSE of two clean flights differ by
up to 3x. At 20x the flights here ran 0 ticks behind and repeated to the micrometre, and they
take no longer. The spoofing flights run at 10x (a loaded stub locked 2-3 ticks behind at
20x) and the lossy link at 2x without lockstep (see ``testkit.bench.faults.LOSSY_SPEED``).
"""

from __future__ import annotations

import pytest

from testkit.bench.faults import fly

SPEED = 20.0
#: test1_circle flown to its end (its waypoints run out after ~35 s of survey): the RMSE of the
#: whole survey repeats (0.0150 m in three flights) though the take-off hand-over varies in
#: vehicle time from flight to flight; over the first 5 s it varied by up to 40 %
DURATION_S = 40.0
#: the survey seconds of scenario 3 (planner) flown for the lossy-link comparison
DURATION3_S = 15.0


def explain(run) -> str:
    return run.explain()


@pytest.fixture(scope="session")
def clean_run(tmp_path_factory):
    """test1_circle, whole survey, through a clean proxy: the reference of the faulty flights."""
    run = fly("clean", tmp_path_factory.mktemp("clean"), speed=SPEED, duration_s=DURATION_S)
    assert run.returncode == 0 and run.rmse_m is not None, run.explain()
    return run
