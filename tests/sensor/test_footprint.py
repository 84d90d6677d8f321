"""The sensor footprint contract and the disc; every rasterizer reads the footprint it is given."""

import math

import numpy as np
import pytest

from companion.evaluation.baselines import lawnmower, lawnmower_length
from companion.evaluation.metrics import CoverageRaster
from companion.maps import GridMap
from companion.planner.residual import CoverageField
from companion.sensor import Disc, Footprint, as_footprint

BOUNDS = (-10.0, 10.0, -10.0, 10.0)


class Square:
    """A test footprint: the axis-aligned square of half-side ``h`` (a different sensor)."""

    def __init__(self, h):
        self.h = h

    @property
    def reach(self):
        return self.h * math.sqrt(2.0)

    @property
    def swath(self):
        return 2.0 * self.h

    @property
    def area(self):
        return 4.0 * self.h**2

    def weights(self, d_north, d_east, edge):
        wn = np.clip((self.h - np.abs(d_north)) / edge + 0.5, 0.0, 1.0)
        we = np.clip((self.h - np.abs(d_east)) / edge + 0.5, 0.0, 1.0)
        return wn * we

    def swept(self, d_north, d_east, segment):
        seg = np.asarray(segment, dtype=float)
        sn, se = seg[..., 0], seg[..., 1]
        n = max(2, int(np.ceil(np.max(np.hypot(sn, se)) / (0.25 * self.h))) + 1)
        out = np.zeros(np.broadcast(d_north, d_east, sn).shape, dtype=bool)
        for t in np.linspace(0.0, 1.0, n):
            out |= (np.abs(d_north - t * sn) <= self.h) & (np.abs(d_east - t * se) <= self.h)
        return out


@pytest.fixture
def uniform():
    return GridMap(np.ones((21, 21)), (BOUNDS[0], BOUNDS[2]), 1.0)


def test_disc_members():
    d = Disc(1.5)
    assert isinstance(d, Footprint)
    assert (d.reach, d.swath) == (1.5, 3.0)
    assert d.area == pytest.approx(math.pi * 2.25)
    w = d.weights(np.array([0.0, 1.5, 3.0]), np.zeros(3), 0.1)
    assert list(w) == [1.0, 0.5, 0.0]
    seen = d.swept(np.array([2.0, 2.0, 5.0, -1.6]), np.array([1.4, 1.6, 0.0, 0.0]), np.array([4.0, 0.0]))
    assert list(seen) == [True, False, True, False]


def test_as_footprint():
    assert as_footprint(2) == Disc(2.0)
    sq = Square(1.0)
    assert as_footprint(sq) is sq
    with pytest.raises(ValueError, match="positive"):
        as_footprint(-1.0)
    with pytest.raises(TypeError, match="Footprint"):
        as_footprint("wide")


def test_score_raster_stamps_the_given_footprint(uniform):
    sq = Square(1.0)
    raster = CoverageRaster(uniform, sq)
    assert raster.cell_north <= sq.swath / 10 + 1e-12
    raster.stamp_points([[0.0, 0.0]])
    assert raster.covered_area() == pytest.approx(4.0, rel=0.02)  # the square, not the disc
    disc = CoverageRaster(uniform, 1.0)
    disc.stamp_points([[0.0, 0.0]])
    assert disc.covered_area() == pytest.approx(math.pi, rel=0.02)
    # the upper bound reads the footprint's swath and area
    assert raster.upper_bound(0.0) == pytest.approx(4.0 / 400.0, rel=0.02)


def test_lawnmower_lanes_are_a_swath_apart():
    sq = Square(2.0)  # swath 4 m
    path = lawnmower(BOUNDS, (-10, -10), sq)
    mid = np.abs(path[:, 0]) < 1e-6  # lanes run north (square bounds: along axis 0) and cross 0
    lanes = np.unique(np.round(path[mid, 1], 6))
    assert len(lanes) == 5 and np.allclose(np.diff(lanes), 4.0)
    assert lawnmower_length(BOUNDS, (-10, -10), sq) < lawnmower_length(BOUNDS, (-10, -10), 1.0)


def test_disc_swept_in_a_batch_matches_one_by_one():
    d = Disc(1.0)
    rng = np.random.default_rng(3)
    segs = rng.normal(size=(40, 2)) * 2.0
    segs[5] = 0.0  # a point
    dn, de = rng.uniform(-4, 4, (40, 7, 1)), rng.uniform(-4, 4, (40, 1, 9))
    batch = d.swept(dn, de, segs[:, None, None, :])
    one = np.stack([d.swept(dn[k], de[k], segs[k]) for k in range(40)])
    assert np.array_equal(batch, one)


def test_coverage_field_batch_commit_marks_the_same_nodes():
    rng = np.random.default_rng(5)
    pts = np.cumsum(rng.normal(size=(200, 2)), axis=0) * 0.6
    pts = np.clip(pts, -9.0, 9.0)
    a, b = CoverageField(BOUNDS, 1.0), CoverageField(BOUNDS, 1.0)
    for p, q in zip(pts, pts[1:]):
        a.add_segment(p, q)
        a.commit()  # one at a time
        b.add_segment(p, q)
    b.add_segment([-9.0, -9.0], [9.0, 9.0])  # a long one (marked on its own)
    a.add_segment([-9.0, -9.0], [9.0, 9.0])
    a.commit()
    b.commit()  # all at once
    assert np.array_equal(a.raster, b.raster) and a.raster.sum() > 0


def test_coverage_field_marks_the_given_footprint():
    sq = Square(1.0)
    f = CoverageField(BOUNDS, sq)
    assert f.cell == pytest.approx(1.0)  # half the swath
    f.add_segment([0.0, 0.0], [0.0, 0.0])
    f.commit()
    # a square footprint sees its corner region (1, 1) that the disc of radius 1 does not
    assert f.raster.sum() > 0
    corner = ((f.origin + f.cell * np.array([[i, j] for i in range(f.shape[0]) for j in range(f.shape[1])])))
    marked = corner[f.raster.reshape(-1) > 0]
    assert np.any(np.all(np.abs(marked) >= 0.99, axis=1))
    d = CoverageField(BOUNDS, 1.0)
    d.add_segment([0.0, 0.0], [0.0, 0.0])
    d.commit()
    assert d.raster.sum() < f.raster.sum()
