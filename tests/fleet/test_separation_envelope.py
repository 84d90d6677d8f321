"""The envelope's separation limit (a fleet member too close is a failsafe) and the claimed
surface's derivatives."""

from dataclasses import dataclass

import numpy as np

from companion.fleet.surface import ClaimedSurface
from companion.maps import GaussianMixture
from companion.mission.envelope import Envelope
from companion.planner.residual import CoverageField, ResidualMap


@dataclass
class _Near:
    other: tuple
    min_separation_m: float = 2.0
    vertical_separation_m: float = 1.0

    def nearest(self, position_ned):
        dh = float(np.hypot(position_ned[0] - self.other[0], position_ned[1] - self.other[1]))
        return dh, abs(position_ned[2] - self.other[2]), 7


def _env(sep):
    return Envelope(vertical_m=1.0, horizontal_m=3.0, ceiling_down_m=-10.0, separation=sep)


def test_a_member_too_close_in_the_same_layer_is_a_separation_breach():
    b = _env(_Near((1.0, 0.0, -1.0))).check((0.0, 0.0, -1.2), None)
    assert b is not None and b.kind == "separation" and "member 7" in b.detail


def test_another_layer_or_far_enough_is_no_breach():
    assert _env(_Near((1.0, 0.0, -3.0))).check((0.0, 0.0, -1.0), None) is None  # 2 m below
    assert _env(_Near((2.5, 0.0, -1.0))).check((0.0, 0.0, -1.0), None) is None  # 2.5 m away
    assert _env(None).check((0.0, 0.0, -1.0), None) is None


def test_claimed_surface_derivatives_match_finite_differences():
    gm = GaussianMixture.from_std([0.5, 0.5], [[0, 0], [3, 1]], [[1.5, 1.5], [2, 1]], bounds=(-10, 10, -10, 10))
    field = CoverageField(gm.bounds, 1.0)
    field.add_segment([0, 0], [2, 0])
    field.commit()
    s = ClaimedSurface(ResidualMap(gm, field), [[3, 1], [-1, 2]], 2.0)
    x, e = np.array([1.3, 0.7]), 1e-5
    num_g = [(s.value(x + d) - s.value(x - d)) / (2 * e) for d in (np.array([e, 0]), np.array([0, e]))]
    np.testing.assert_allclose(s.gradient(x), num_g, rtol=1e-5, atol=1e-10)
    num_h = np.stack([(s.gradient(x + d) - s.gradient(x - d)) / (2 * e) for d in (np.array([e, 0]), np.array([0, e]))])
    np.testing.assert_allclose(s.hessian(x[None])[0], num_h, rtol=1e-4, atol=1e-9)
    v, g, h = s.value_gradient_hessian(x)
    assert v == s.value(x) and np.allclose(g, s.gradient(x)) and np.allclose(h, num_h, rtol=1e-4, atol=1e-9)
    assert s.value(np.array([3.0, 1.0])) < 0.05 * ResidualMap(gm, field).value(np.array([3.0, 1.0]))  # dented
    s.set_claims(np.zeros((0, 2)))
    assert s.value(x) == ResidualMap(gm, field).value(x)
