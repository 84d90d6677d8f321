"""Issue 15: `companion bench coverage --sensor` on a tiny case (the harness, not the figures)."""

import numpy as np
import pytest

from companion.maps import GaussianMixture
from companion.sensor import Camera, Disc, best_altitude
from testkit.bench.sensor_coverage import ALTITUDE_LIMITS, METHODS, flown_sensor, run_sensor, sensor_model, summarize


def test_sensor_bench_scores_every_method_with_the_model_at_its_altitude():
    gm = GaussianMixture.from_std([0.6, 0.4], [[1.0, 1.0], [-2.0, -1.5]], [[1.0, 1.0], [0.8, 1.2]],
                                  bounds=(-4.0, 4.0, -4.0, 4.0))
    cam = sensor_model("down")
    chosen = flown_sensor("aware_wmax", cam)
    assert isinstance(chosen, Camera) and chosen.altitude_m == pytest.approx(best_altitude(cam, ALTITUDE_LIMITS))
    assert flown_sensor("blind", cam) is cam and flown_sensor("aware_wmax", Disc(1.0)) == Disc(1.0)
    recs = run_sensor([("tiny", gm, np.array([[3.0, -3.0]]))], cam, 0.7, 20_000, log=lambda _: None)
    (rec,) = recs
    assert set(rec["scores"]) == set(METHODS)
    for m in METHODS:
        s = np.array(rec["scores"][m])
        assert np.all(0 < s) and np.all(s <= 1)
        if m != "aware":  # one run scored at growing budgets (aware flies one plan per budget)
            assert np.all(np.diff(s) >= -1e-12)
    hs = rec["aware_altitudes_m"]
    assert len(hs) == len(s) and all(ALTITUDE_LIMITS[0] <= h <= ALTITUDE_LIMITS[1] for h in hs)
    assert hs[0] >= hs[-1]  # a short budget flies at least as high as the full one (wider, worse)
    lines = []
    out = summarize(recs, "down", cam, out=lines.append)
    assert "aware_vs_blind_gain@25%" in out["goals"] and any("aware vs blind at 25 %" in l for l in lines)


def test_unknown_bench_sensor_is_refused():
    with pytest.raises(ValueError, match="unknown sensor"):
        sensor_model("lidar")


def test_bench_sensor_bad_speed_exits_2(capsys):
    from companion.cli import main

    rc = main(["bench", "coverage", "--sensor", "down", "--speed", "-1", "--no-six-near", "--maps", "1", "--starts", "1"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--speed" in err[0]
