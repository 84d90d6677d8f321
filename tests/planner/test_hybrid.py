"""The hybrid algorithm: Test 1 of the thesis, switching, convergence to true maxima."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from companion.maps import GaussianMixture, random_mixture
from companion.planner import METHODS, HybridOptimizer, gm_oracle, maximize
from companion.planner.verify import check_local_maximum

HYBRIDS = ["A+GD", "A+HB", "A+NE", "A+TM", "A+TRN"]


@pytest.fixture
def test1():
    return GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[1.0, 2.0]])


@pytest.mark.parametrize("x0", [(-1.5, 2.0), (-5.0, -5.0)])
@pytest.mark.parametrize("adaptive_local", [False, True])
def test_thesis_test1_hybrids_beat_adaptive(test1, x0, adaptive_local):
    base = maximize(test1, x0, "Adaptive")
    assert base.converged and np.linalg.norm(base.x) < 1e-3
    for method in HYBRIDS:
        res = maximize(test1, x0, method, adaptive_local=adaptive_local)
        assert res.converged, method
        assert np.linalg.norm(res.x) < 1e-3, method
        # the thesis: ~25 against ~75-90; "clearly fewer" = at most half
        assert res.iterations <= base.iterations / 2, (method, res.iterations, base.iterations)
        assert res.switches and res.switches[0][1] == "local"


def test_adaptive_never_switches(test1):
    res = maximize(test1, (-5, -5), "Adaptive")
    assert res.switches == []


def test_path_records_every_iterate(test1):
    res = maximize(test1, (-5, -5), "A+HB")
    assert res.path.shape == (res.iterations + 1, 2)
    np.testing.assert_array_equal(res.path[0], [-5, -5])
    np.testing.assert_array_equal(res.path[-1], res.x)
    assert np.linalg.norm(res.path[-1] - res.path[-2]) <= 1e-4


def test_iteration_cap_reports_non_convergence(test1):
    res = maximize(test1, (-5, -5), "Adaptive", max_iter=5)
    assert not res.converged and res.iterations == 5


def test_supervisor_rule_is_min_second_difference_against_m(test1):
    opt = HybridOptimizer(test1, "A+HB")
    # at the peak both axes curve down by more than m; far away neither does
    assert opt.supervisor_wants_local(np.array([0.0, 0.0]))
    assert not opt.supervisor_wants_local(np.array([-6.0, -6.0]))
    # 1.5 std out along east: north curves down, east curves up -> still local (min rule)
    x = np.array([0.0, 3.0])
    sd = test1.second_differences(x, 0.1)
    assert sd[0] <= -opt.m and sd[1] > 0
    assert opt.supervisor_wants_local(x)


def test_switch_restarts_the_entering_method(test1):
    opt = HybridOptimizer(test1, "A+HB")
    opt.reset(np.array([-5.0, -5.0]))
    while opt.mode == "global":
        x_before = opt.x.copy()
        opt.step()
    lm = opt.local_method
    # the local method was reset at the switch point, then took one step from it
    np.testing.assert_array_equal(lm.x_prev, x_before)


def test_works_on_a_discrete_map(test1):
    grid = test1.discretize(0.1, (-8, 8, -8, 8))
    for method in ["Adaptive", "A+HB", "A+TRN"]:
        res = maximize(grid, (-5, -5), method, adaptive_local=True)
        assert res.converged
        assert np.linalg.norm(res.x) < 0.1


def test_unknown_method_and_bad_start(test1):
    with pytest.raises(ValueError, match="unknown method"):
        maximize(test1, (0, 0), "Newton")
    with pytest.raises(ValueError, match="finite"):
        maximize(test1, (np.nan, 0), "A+HB")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 8),
    method=st.sampled_from(sorted(METHODS)),
    adaptive_local=st.booleans(),
    x0=st.tuples(st.floats(-12, 12), st.floats(-12, 12)),
)
def test_converged_means_a_local_maximum(seed, n, method, adaptive_local, x0):
    """Whenever a run converges, it ends where the gradient ~ 0 and the Hessian is negative
    definite. For the fixed Table 2.1 steps 'gradient ~ 0' is what the stopping rule can
    promise: a step of at most tol with a step size ~ 1/L bounds ||grad h|| by a few tol * L
    (L: the oracle's curvature). The sign-adapted steps promise more: the peak itself."""
    gm = random_mixture(n, np.random.default_rng(seed))
    tol = 1e-4
    res = maximize(gm, x0, method, tol=tol, adaptive_local=adaptive_local, max_iter=600)
    if not res.converged:
        return
    assert np.all(np.linalg.eigvalsh(gm.hessian(res.x)) < 0)
    if method in ("A+GD", "A+HB", "A+NE", "A+TM") and not adaptive_local:
        L, _ = gm_oracle(gm)
        assert np.linalg.norm(gm.gradient(res.x)) <= 10 * tol * L
    else:
        # These reach the peak itself (SPEC §4); fixed Table 2.1 steps may stop early on a
        # flat peak, where tol / a is a long way from the top.
        check = check_local_maximum(gm, res.x, radius=0.05)
        assert check.verified, (res.x, check)
