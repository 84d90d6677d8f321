"""Map sources for flight: the file source and the simulated estimator (Fig. 1.3's loop)."""

import math
import os

import numpy as np
import pytest

from companion.errors import InputError, MapError
from companion.maps import GaussianMixture, GridMap
from companion.maps.sources import EstimatorConfig, FileMapSource, SimulatedEstimator, check_map

MAP_A = """type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 0.5, mean: [3.0, -2.0], std: [1.0, 2.0]}
  - {weight: 0.5, mean: [-4.0, 5.0], std: [2.0, 1.0]}
"""
MAP_B = MAP_A.replace("[3.0, -2.0]", "[1.0, 1.0]")


def _write_atomic(path, text):
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_in_place(path, text):
    with open(path, "w") as f:
        f.write(text)
    st = os.stat(path)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))  # mtime moves even on coarse clocks


def test_file_source_loads_reloads_on_change_and_ignores_unchanged(tmp_path):
    path = tmp_path / "map.yaml"
    _write_atomic(path, MAP_A)
    src = FileMapSource(path)
    first = src.poll()
    assert isinstance(first, GaussianMixture) and np.allclose(first.means[0], [3.0, -2.0])
    assert src.current is first and src.last_error is None
    assert src.poll() is None  # unchanged
    _write_in_place(path, MAP_A)  # touched, same content
    assert src.poll() is None and src.reloads == 1
    _write_atomic(path, MAP_B)
    second = src.poll()
    assert second is not None and np.allclose(second.means[0], [1.0, 1.0])
    assert src.current is second and src.reloads == 2
    assert src.poll() is None


@pytest.mark.parametrize(
    "bad, message",
    [
        (MAP_A[: len(MAP_A) // 2 + 7], ""),  # cut in the middle of a component
        ("", "empty"),
        ("type: gaussian_mixture\nbounds: [-10, 10, -10, 10]\ncomponents:\n  - {weight: -1, mean: [0, 0], std: [1, 1]}\n", "negative"),
        ("type: gaussian_mixture\ncomponents: [{weight: 1, mean: [0, .nan], std: [1, 1]}]\n", "NaN"),
        ("{{{ not yaml", "YAML"),
    ],
)
def test_file_source_survives_partial_or_invalid_file(tmp_path, bad, message):
    path = tmp_path / "map.yaml"
    _write_atomic(path, MAP_A)
    src = FileMapSource(path)
    good = src.poll()
    assert good is not None
    _write_in_place(path, bad)
    assert src.poll() is None
    assert src.current is good
    assert src.last_error and "map.yaml" in src.last_error and "keeping the previous map" in src.last_error
    assert message in src.last_error
    refusals = src.refusals
    assert src.poll() is None and src.refusals == refusals  # the same bad file is not parsed again
    _write_atomic(path, MAP_B)  # the producer recovers
    assert src.poll() is not None and src.last_error is None


def test_file_source_partial_npz_and_missing_file(tmp_path):
    path = tmp_path / "map.npz"
    values = np.random.default_rng(0).random((20, 20))
    np.savez(path, values=values, bounds=np.array([-5.0, 5.0, -5.0, 5.0]))
    src = FileMapSource(path)
    good = src.poll()
    assert isinstance(good, GridMap)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 3])
    assert src.poll() is None and src.current is good and "map.npz" in src.last_error
    path.unlink()
    assert src.poll() is None and src.current is good and "cannot read" in src.last_error


def test_file_source_with_no_file_yet(tmp_path):
    src = FileMapSource(tmp_path / "later.yaml")
    assert src.poll() is None and src.current is None and "later.yaml" in src.last_error
    _write_atomic(tmp_path / "later.yaml", MAP_A)
    assert src.poll() is not None


def test_check_map_refuses_non_maps():
    with pytest.raises(MapError):
        check_map(object())

    class Bad:
        bounds = (0.0, 1.0, 0.0, 1.0)

        def value(self, xy):
            return np.nan

        def gradient(self, xy):
            return np.zeros(2)

    with pytest.raises(MapError, match="value"):
        check_map(Bad())


# -- simulated estimator --------------------------------------------------------------------
@pytest.fixture
def prior():
    return GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[4.0, 4.0]], (-10.0, 10.0, -10.0, 10.0))


def _fly(est, points, t0, t1, n=50):
    new = []
    for k, t in enumerate(np.linspace(t0, t1, n)):
        p = points[0] + (points[1] - points[0]) * k / (n - 1)
        m = est.observe(p, t)
        if m is not None:
            new.append(m)
    return new


def test_estimator_drops_uncertainty_under_the_footprint(prior):
    cfg = EstimatorConfig(period_s=1.0, p_detect=0.8, regrow_time_s=30.0, sensor_radius_m=1.0)
    est = SimulatedEstimator(prior, cfg, np.random.default_rng(0))
    a, b = np.array([0.0, -3.0]), np.array([0.0, 3.0])
    maps = _fly(est, (a, b), 0.0, 1.0)
    assert len(maps) == 1 and est.poll() is maps[0] and est.poll() is None
    m = maps[0]
    assert isinstance(m, GridMap)
    on = np.array([[0.0, y] for y in np.linspace(-3, 3, 7)])
    assert np.allclose(m.value(on), 0.2 * prior.value(on), rtol=0.02)
    off = np.array([[5.0, 0.0], [-4.0, 4.0]])
    assert np.allclose(m.value(off), prior.value(off), rtol=0.02)
    # smooth rim: partly reduced between r - edge/2 and r + edge/2
    rim = m.value([[1.0, 0.0]]) / prior.value([[1.0, 0.0]])
    assert 0.2 < rim[0] < 1.0


def test_estimator_regrows_toward_the_prior(prior):
    cfg = EstimatorConfig(period_s=1.0, p_detect=0.9, regrow_time_s=10.0)
    est = SimulatedEstimator(prior, cfg)
    x = np.array([[-9.0, -7.0]])
    h0 = prior.value(x)[0]
    maps = _fly(est, (np.array([-9.0, -9.0]), np.array([-9.0, -5.0])), 0.0, 1.0)
    low = maps[-1].value(x)[0]
    assert low == pytest.approx(0.1 * h0, rel=0.02)
    # then fly away for 10 s (never within 2 m of x): x relaxes toward the prior, tau = 10 s
    maps = _fly(est, (np.array([-9.0, -5.0]), np.array([-5.0, 9.0])), 1.0, 11.0, n=201)
    assert len(maps) == 10 and est.published == 11
    expect = h0 + (low - h0) * math.exp(-10.0 / 10.0)
    assert est.current.value(x)[0] == pytest.approx(expect, rel=0.02)
    # and what was flown over in the last period dropped
    y = np.array([[-5.2, 8.3]])
    assert est.current.value(y)[0] < 0.2 * prior.value(y)[0]


def test_estimator_maps_are_always_valid(prior):
    cfg = EstimatorConfig(period_s=0.5, p_detect=1.0, regrow_time_s=1e9, noise_std=0.3, edge_m=0.0)
    est = SimulatedEstimator(prior, cfg, np.random.default_rng(1))
    rng = np.random.default_rng(2)
    t = 0.0
    for _ in range(400):
        t += 0.1
        m = est.observe(rng.uniform(-10, 10, 2), t)
        if m is not None:
            assert isinstance(m, GridMap)
            assert np.all(np.isfinite(m.values)) and np.all(m.values >= 0) and m.values.sum() > 0
    assert est.published > 50
    before = est.current
    assert est.observe([np.nan, 0.0], t + 1.0) is None
    assert "refused" in est.last_error and est.current is before


def test_estimator_refuses_a_map_of_zero_mass_and_keeps_the_previous():
    prior = GridMap(np.ones((6, 6)), (0.0, 0.0), 1.0)
    cfg = EstimatorConfig(period_s=1.0, p_detect=1.0, regrow_time_s=1e12, sensor_radius_m=20.0, edge_m=0.0)
    est = SimulatedEstimator(prior, cfg)
    assert est.observe([2.5, 2.5], 0.5) is None
    assert est.observe([2.5, 2.5], 1.0) is None  # everything detected: zero mass is not a map
    assert est.current is prior and "zero" in est.last_error


def test_estimator_config_is_checked():
    with pytest.raises(InputError, match="p_detect"):
        EstimatorConfig(p_detect=1.5)
    with pytest.raises(InputError, match="period_s"):
        EstimatorConfig(period_s=0.0)
