"""A mixture's local maxima, climbed from every mean at once, are the one-by-one climbs'."""

import numpy as np
import pytest

from companion.maps import GaussianMixture, random_mixture
from companion.planner.hybrid import maximize
from companion.planner.peaks import Candidates, climb_all, local_maxima


@pytest.mark.parametrize("seed", range(6))
def test_vectorized_climbs_find_the_one_by_one_maxima(seed):
    gm = random_mixture(15, np.random.default_rng(seed), bounds=(-15, 15, -15, 15))
    one = np.array([maximize(gm, mu, "A+TRN", tol=1e-6, max_iter=200).x for mu in gm.means])
    batch = climb_all(gm, gm.means)
    assert np.max(np.hypot(*(batch - one).T)) < 1e-5
    pts, vals = local_maxima(gm)
    assert np.all(np.diff(vals) <= 0)  # highest first
    for p in pts:  # each is a maximum: no higher point nearby
        ring = p + 0.05 * np.stack([np.cos(np.linspace(0, 6.28, 12)), np.sin(np.linspace(0, 6.28, 12))], 1)
        assert np.all(gm.value(ring) <= gm.value(p) + 1e-12)


def test_candidates_leave_out_points_that_can_never_qualify():
    gm = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 1.0]], bounds=(-15, 15, -15, 15))
    c = Candidates(gm)
    pts = c._ensure()
    assert np.all(gm.value(pts) > 1e-3 * c.h_ref)
    assert len(pts) < 48 * 48  # the far field of a single narrow peak is gone
