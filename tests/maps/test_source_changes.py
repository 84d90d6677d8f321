"""Issue 12 item 1: a map source reports a map once per real change of content.

The file's identity and digest are recorded at load (the initial map is never an update), a
touch is not an update, and a refused content is remembered by digest whatever the error, so
it is never parsed again. The simulated estimator publishes once per change too.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from companion.maps import (EstimatorConfig, FileMapSource, GaussianMixture, GridMap, MapLimits,
                            SimulatedEstimator, load_map, parse_map)

MAP_A = """type: gaussian_mixture
bounds: [-10, 10, -10, 10]
components:
  - {weight: 0.5, mean: [3.0, -2.0], std: [1.0, 2.0]}
  - {weight: 0.5, mean: [-4.0, 5.0], std: [2.0, 1.0]}
"""
MAP_B = MAP_A.replace("[3.0, -2.0]", "[1.0, 1.0]")


def _atomic(path, text):
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _touch(path, step_ns=1_000_000):
    st = os.stat(path)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + step_ns))


class CountingParser:
    """parse_map that counts its calls (and can be told to fail with any exception)."""

    def __init__(self, fail: BaseException | None = None):
        self.calls = 0
        self.fail = fail

    def __call__(self, data, path, limits):
        self.calls += 1
        if self.fail is not None:
            raise self.fail
        return parse_map(data, path, limits)


def test_the_initial_file_is_not_an_update(tmp_path):
    path = tmp_path / "map.yaml"
    _atomic(path, MAP_A)
    umap = load_map(path)
    parser = CountingParser()
    src = FileMapSource(path, loader=parser, initial=umap)
    for _ in range(3):
        assert src.poll() is None
    assert src.reloads == 0 and parser.calls == 0 and src.current is umap and src.last_error is None
    _atomic(path, MAP_B)
    new = src.poll()
    assert new is not None and np.allclose(new.means[0], [1.0, 1.0]) and src.reloads == 1
    assert src.poll() is None and parser.calls == 1


def test_an_initial_map_without_a_stamp_takes_the_file_as_seen(tmp_path):
    path = tmp_path / "map.yaml"
    _atomic(path, MAP_A)
    umap = GaussianMixture.from_std([0.5, 0.5], [[3, -2], [-4, 5]], [[1, 2], [2, 1]], (-10, 10, -10, 10))
    src = FileMapSource(path, initial=umap)
    assert src.poll() is None and src.reloads == 0


def test_a_touch_or_a_rewrite_of_the_same_bytes_is_not_an_update(tmp_path):
    path = tmp_path / "map.yaml"
    _atomic(path, MAP_A)
    parser = CountingParser()
    src = FileMapSource(path, loader=parser)
    assert src.poll() is not None and parser.calls == 1
    _touch(path)
    assert src.poll() is None
    _atomic(path, MAP_A)  # new inode, same content
    assert src.poll() is None
    assert parser.calls == 1 and src.reloads == 1


@pytest.mark.parametrize("error", [RecursionError("deep"), MemoryError(), TimeoutError("slow"), KeyError("x"),
                                   ZeroDivisionError("0"), RuntimeError("parser bug")])
def test_a_refused_content_is_remembered_whatever_the_error(tmp_path, error):
    path = tmp_path / "map.yaml"
    _atomic(path, MAP_A)
    parser = CountingParser(fail=error)
    src = FileMapSource(path, loader=parser)
    assert src.poll() is None and parser.calls == 1
    assert src.last_error and "map.yaml" in src.last_error and "keeping the previous map" in src.last_error
    _touch(path)
    assert src.poll() is None
    _atomic(path, MAP_A)  # the same bad bytes again, new inode
    assert src.poll() is None
    assert parser.calls == 1 and src.refusals == 1
    parser.fail = None
    _atomic(path, MAP_B)  # new content is parsed
    assert src.poll() is not None and parser.calls == 2 and src.last_error is None


def test_a_5000_deep_yaml_is_refused_once_and_fast(tmp_path):
    path = tmp_path / "map.yaml"
    _atomic(path, MAP_A)
    src = FileMapSource(path, initial=load_map(path))
    good = src.current
    _atomic(path, "type: gaussian_mixture\ncomponents: " + "[" * 5000 + "]" * 5000 + "\n")
    t0 = time.perf_counter()
    assert src.poll() is None
    assert time.perf_counter() - t0 < 30  # generous: a hang would be caught, timing is the bench's job
    assert "nested deeper than 64" in src.last_error and src.current is good
    refusals = src.refusals
    _touch(path)
    assert src.poll() is None and src.refusals == refusals


def test_a_fifo_or_a_folder_in_place_of_the_map_is_refused_without_blocking(tmp_path):
    path = tmp_path / "map.yaml"
    os.mkfifo(path)
    src = FileMapSource(path)
    assert src.poll() is None and "FIFO" in src.last_error
    assert src.poll() is None and src.refusals == 1  # not tried again while it is the same FIFO
    path.unlink()
    path.mkdir()
    assert src.poll() is None and "folder" in src.last_error


def test_a_file_over_the_size_limit_is_refused_before_reading(tmp_path):
    path = tmp_path / "map.npz"
    with open(path, "wb") as f:
        f.truncate(2_000_000)  # sparse: nothing is written
    src = FileMapSource(path, limits=MapLimits(max_file_bytes=1_000_000))
    assert src.poll() is None and "more than the 1000000 allowed" in src.last_error


# -- the simulated estimator ---------------------------------------------------------------
@pytest.fixture
def prior():
    return GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[4.0, 4.0]], (-10.0, 10.0, -10.0, 10.0))


def test_the_estimator_publishes_nothing_when_nothing_changed(prior):
    cfg = EstimatorConfig(period_s=1.0, regrow_time_s=float("inf"))
    est = SimulatedEstimator(prior, cfg)
    for t in np.arange(0.1, 5.0, 0.1):  # far outside the map: nothing swept, nothing regrows
        assert est.observe([50.0, 50.0], float(t)) is None
    assert est.published == 0 and est.poll() is None


def test_the_estimator_publishes_once_per_change(prior):
    cfg = EstimatorConfig(period_s=1.0, regrow_time_s=float("inf"))
    est = SimulatedEstimator(prior, cfg)
    maps = [m for t in np.arange(0.1, 1.05, 0.1) if (m := est.observe([0.0, 0.1 * t], float(t))) is not None]
    assert len(maps) == 1 and est.poll() is maps[0] and est.poll() is None
    # leaving the map sweeps a last segment (one more change), then nothing changes any more
    leaving = [est.observe([50.0, 50.0], float(t)) for t in np.arange(1.1, 2.05, 0.1)]
    assert sum(m is not None for m in leaving) == 1 and est.published == 2
    away = [est.observe([50.0, 50.0], float(t)) for t in np.arange(2.1, 6.0, 0.1)]
    assert all(m is None for m in away) and est.published == 2 and isinstance(est.current, GridMap)
