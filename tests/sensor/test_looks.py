"""Issue 15: looks within a pass keep the best, independent passes compound
(``companion.sensor.looks``), in the score (``CoverageRaster``) and the planner's residual
(``CoverageField``); the disc is unchanged."""

import numpy as np
import pytest

from companion.evaluation.metrics import CoverageRaster
from companion.maps import GaussianMixture
from companion.planner.residual import CoverageField
from companion.sensor import Camera, Detection, Disc, PassLooks, RangeSensor, looks_of

BOUNDS = (-10.0, 10.0, -10.0, 10.0)
GM = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=BOUNDS)


def _centre(raster):
    i = int(np.argmin(np.abs(raster.north)))
    j = int(np.argmin(np.abs(raster.east)))
    return float(raster.coverage[i, j])


def test_pass_fold_by_hand():
    """Cell 0: a pass of looks 0.5, 0.6, 0.4 (0.1 m apart, gap 1 m) is its best, 0.6; a look
    0.5 at 3 m starts a second pass: 1 - 0.4 * 0.5 = 0.8; two looks at 10 and 10.5 m (best
    0.3) a third: 1 - 0.4 * 0.5 * 0.7 = 0.86. Cell 1: one look 0.7. Order of the hits does
    not matter."""
    a, b = PassLooks(3, 1.0), PassLooks(3, 1.0)
    a.add([0, 0, 0], [0.0, 0.1, 0.2], [0.5, 0.6, 0.4])
    assert a.probability()[0] == pytest.approx(0.6, abs=1e-6)
    a.add([0], [3.0], [0.5])
    assert a.probability()[0] == pytest.approx(0.8, abs=1e-6)
    a.add([0, 1, 0], [10.5, 0.0, 10.0], [0.3, 0.7, 0.2])
    assert a.probability()[:2] == pytest.approx([0.86, 0.7], abs=1e-6)
    b.add([0, 0, 1, 0, 0, 0, 0], [10.0, 3.0, 0.0, 0.2, 0.0, 10.5, 0.1], [0.2, 0.5, 0.7, 0.4, 0.5, 0.3, 0.6])
    assert b.probability() == pytest.approx(a.probability(), abs=1e-6)
    assert a.probability()[2] == 0.0


def test_looks_of_the_models():
    cam = Camera(60, 45, altitude_m=1.5)
    assert looks_of(cam) == "passes" and looks_of(cam.at_altitude(2.0)) == "passes"
    assert looks_of(Camera(60, 45, altitude_m=1.5, looks="best").at_altitude(2.0)) == "best"
    assert looks_of(Disc(1.0)) == "best" and looks_of(RangeSensor(0.5, 2.0, altitude_m=1.0)) == "passes"
    with pytest.raises(ValueError, match="passes or best"):
        Camera(60, 45, looks="all")


def test_score_a_revisit_compounds_and_ticks_of_one_pass_do_not():
    """A range sensor (p = 0.6, r = 1 m) flown across the centre once detects 0.6 there; the
    same line flown back (a second, independent pass) 1 - 0.4^2 = 0.84; with ``looks: best``
    0.6. One pass stamped as 50 or 2000 poses (tick rate) gives the same 0.6."""
    rs = RangeSensor(1.0, 2.0, Detection(p_max=0.6), altitude_m=1.0)
    line = np.array([[0.0, -8.0], [0.0, 8.0]])
    r = CoverageRaster(GM, rs)
    r.stamp_path(line)
    assert _centre(r) == pytest.approx(0.6, abs=1e-6)
    once = r.covered_fraction()
    r.stamp_path(line[::-1])
    assert _centre(r) == pytest.approx(1 - 0.4**2, abs=1e-6)
    assert r.covered_fraction() > once
    best = CoverageRaster(GM, RangeSensor(1.0, 2.0, Detection(p_max=0.6), altitude_m=1.0, looks="best"))
    best.stamp_path(line)
    best.stamp_path(line[::-1])
    assert _centre(best) == pytest.approx(0.6, abs=1e-6)
    assert best.covered_fraction() == pytest.approx(once, rel=1e-6)  # (the passes state is float32)
    for n in (50, 2000):  # the ticks of one pass are one look: the same as the best look
        poses = np.stack([np.zeros(n), np.linspace(-8.0, 8.0, n)], 1)
        t, b = CoverageRaster(GM, rs), CoverageRaster(GM, best.sensor)
        t.stamp_poses(poses, 1.0, np.zeros(3), 0.0)
        b.stamp_poses(poses, 1.0, np.zeros(3), 0.0)
        assert _centre(t) == pytest.approx(0.6, abs=1e-6)
        assert t.covered_fraction() == pytest.approx(b.covered_fraction(), rel=1e-6)
    t.reset()
    assert t.covered_fraction() == 0.0 and t.clock.s == 0.0


def test_the_disc_keeps_the_best_look():
    """The disc (p = 1) is best-look: stamping its path again changes nothing."""
    r = CoverageRaster(GM, Disc(1.0))
    assert r.looks is None
    r.stamp_path(np.array([[0.0, -8.0], [0.0, 8.0]]))
    before = r.coverage.copy()
    r.stamp_path(np.array([[0.0, 8.0], [0.0, -8.0]]))
    assert np.array_equal(r.coverage, before)


def test_residual_compounds_passes_and_keeps_plan_and_flight_apart():
    """A range sensor (p = 0.6): the planned line once, c = 0.6 at its middle; planned back
    over it (a second pass), 1 - 0.4^2 = 0.84 (the residual h (1 - c) is 0.16 h, not 0); the
    same line flown (the flown layer) does not add to the plan's looks: still 0.84."""
    rs = RangeSensor(1.0, 2.0, Detection(p_max=0.6), altitude_m=1.0)
    f = CoverageField(BOUNDS, rs, cell=0.25)
    f.add_segment([0.0, -6.0], [0.0, 6.0])
    f.commit()
    assert f.value_at([0.0, 0.0]) == pytest.approx(0.6, abs=1 / 255)
    f.add_segment([0.0, 6.0], [0.0, -6.0])
    f.commit()
    assert f.value_at([0.0, 0.0]) == pytest.approx(0.84, abs=1.5 / 255)
    prev = None
    for e in np.linspace(-6.0, 6.0, 49):
        prev = f.sweep_pose(prev, [0.0, e, -1.0], [0.0, 0.0, 0.0], 0.3, rs)
    f.commit()
    assert f.value_at([0.0, 0.0]) == pytest.approx(0.84, abs=1.5 / 255)
    # consecutive segments of one pass are one pass
    g = CoverageField(BOUNDS, rs, cell=0.25)
    xs = np.linspace(-6.0, 6.0, 25)
    for a, b in zip(xs[:-1], xs[1:]):
        g.add_segment([0.0, a], [0.0, b])
    g.commit()
    assert g.value_at([0.0, 0.0]) == pytest.approx(0.6, abs=1 / 255)
    # a new map carries what was seen over as finished passes: one more pass compounds
    h = CoverageField(BOUNDS, rs, cell=0.25)
    h.carry_from(g, changed=lambda pts: np.zeros(pts.shape[:-1], dtype=bool))
    h.add_segment([0.0, 6.0], [0.0, -6.0])
    h.commit()
    assert h.value_at([0.0, 0.0]) == pytest.approx(0.84, abs=2 / 255)
