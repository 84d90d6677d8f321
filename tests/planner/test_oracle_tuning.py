"""Algorithm 2.3 and Table 2.1 against the thesis's reference values (SPEC §4)."""

import math

import numpy as np
import pytest

from companion.maps import GaussianMixture, load_map
from companion.planner import gm_oracle, grid_oracle, map_oracle, optimal_parameters


@pytest.fixture
def test1():
    return GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 2.0]])


def test_oracle_of_test1(test1):
    L, m = gm_oracle(test1)
    assert L == pytest.approx(1 / (4 * math.pi), rel=1e-12)
    assert m == pytest.approx(1 / (16 * math.pi), rel=1e-12)


def test_table_2_3_with_the_hb_erratum(test1):
    L, m = gm_oracle(test1)
    gd = optimal_parameters("GD", L, m)
    ne = optimal_parameters("NE", L, m)
    hb = optimal_parameters("HB", L, m)
    tm = optimal_parameters("TM", L, m)
    assert round(gd.a, 4) == 20.1062
    assert (round(ne.a, 4), round(ne.b, 4)) == (15.4663, 0.2864)
    assert (round(hb.a, 4), round(hb.b, 4)) == (22.3402, 0.1111)  # Table 2.3 prints GD's a
    assert (round(tm.a, 4), round(tm.b, 4), round(tm.c, 4), round(tm.d, 4)) == (18.8496, 0.1667, 0.1111, 0.3333)


def test_oracle_m_is_the_smallest_not_zero():
    """Erratum: m starts at +inf; with 0 it would never update."""
    gm = GaussianMixture.from_std([0.5, 0.5], [[0, 0], [5, 5]], [[1, 1], [3, 2]])
    L, m = gm_oracle(gm)
    per = [0.5 / (2 * math.pi) * v for v in (1, 1 / (27 * 2), 1 / (8 * 3))]
    assert m == pytest.approx(min(per)) and m > 0
    assert L == pytest.approx(max(per))


def test_oracle_full_covariance_uses_eigenvalues():
    cov = np.array([[2.0, 0.8], [0.8, 1.0]])
    gm = GaussianMixture([1.0], [[0, 0]], [cov])
    L, m = gm_oracle(gm)
    peak = 1 / (2 * math.pi * math.sqrt(np.linalg.det(cov)))
    eig = np.linalg.eigvalsh(np.linalg.inv(cov)) * peak
    assert (L, m) == pytest.approx((eig.max(), eig.min()))
    # and equals the curvature of h at the mean
    assert sorted(-np.linalg.eigvalsh(gm.hessian([0.0, 0.0]))) == pytest.approx(sorted(eig))


def test_five_far_map_reproduces_table_2_4(configs_dir):
    gm = load_map(configs_dir / "maps" / "five_far.yaml")
    L, m = gm_oracle(gm)
    assert round(optimal_parameters("GD", L, m).a, 1) == pytest.approx(113.4, abs=0.1)
    assert round(optimal_parameters("HB", L, m).b, 3) == pytest.approx(0.255, abs=0.001)


def test_grid_oracle_close_to_mixture_oracle(test1):
    grid = test1.discretize(0.05, (-6, 6, -6, 6))
    L, m = grid_oracle(grid)
    L0, m0 = gm_oracle(test1)
    assert L == pytest.approx(L0, rel=0.02) and m == pytest.approx(m0, rel=0.02)
    assert map_oracle(grid) == gm_oracle(test1)  # discretized: the source mixture's oracle


@pytest.mark.parametrize("L, m", [(0.0, 1.0), (1.0, 2.0), (math.nan, 1.0), (1.0, -1.0)])
def test_bad_bounds_refused(L, m):
    with pytest.raises(ValueError):
        optimal_parameters("GD", L, m)


def test_unknown_method_refused():
    with pytest.raises(ValueError, match="unknown"):
        optimal_parameters("XX", 1.0, 0.1)
